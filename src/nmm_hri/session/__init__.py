"""Session files: recorded commands that replay through the pipeline."""

from nmm_hri.session.format import Session, json_schema, load_session, parse_session

__all__ = ["Session", "json_schema", "load_session", "parse_session"]
