"""The pipeline's stages as separate processes over Zenoh (optional extra ``distributed``).

See README.md in this folder for the key expressions and message encodings. The
single-process run (``nmm_hri.pipeline``) stays the default; this package only adds
transport around the same stage code.
"""
