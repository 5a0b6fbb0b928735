"""The licence file matches pyproject.toml; GPL code only in an optional extra that says so."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
GPL_PACKAGES = ("piper-tts",)  # GPL-3.0: the simulated user's voice, a dev/test tool


def _pyproject() -> dict[str, Any]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[\s<>=!~\[;]", r, maxsplit=1)[0].lower() for r in requirements}


def test_the_license_file_is_mit_like_pyproject() -> None:
    project = _pyproject()["project"]
    assert project["license"] == {"text": "MIT"}
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert "Copyright (c) the NMM-HRI developers" in text
    assert "Permission is hereby granted, free of charge" in text


def test_gpl_packages_are_only_in_the_tts_gpl_extra() -> None:
    project = _pyproject()["project"]
    assert not _names(project["dependencies"]) & set(GPL_PACKAGES)
    for extra, requirements in project["optional-dependencies"].items():
        if extra != "tts-gpl":
            assert not _names(requirements) & set(GPL_PACKAGES), extra
    assert set(GPL_PACKAGES) <= _names(project["optional-dependencies"]["tts-gpl"])
    # the extra says what it is, in the comment just above it
    text = (ROOT / "pyproject.toml").read_text()
    above = text[:text.index("\ntts-gpl = [")].splitlines()[-4:]
    assert any("GPL-3.0" in line and line.startswith("#") for line in above), above


def test_the_default_install_includes_the_tts_gpl_extra() -> None:
    makefile = (ROOT / "Makefile").read_text()
    install = (ROOT / "scripts" / "install.sh").read_text()
    make_extras = re.search(r"^EXTRAS \?= (\S+)$", makefile, re.M)
    script_extras = re.search(r"EXTRAS=\$\{EXTRAS:-(\S+)\}", install)
    assert make_extras and script_extras
    extras = set(_pyproject()["project"]["optional-dependencies"])
    for found in (make_extras.group(1), script_extras.group(1)):
        assert "tts-gpl" in found.split(",")
        assert set(found.split(",")) <= extras, found


def test_the_piper_hint_names_an_extra_that_exists() -> None:
    extras = set(_pyproject()["project"]["optional-dependencies"])
    tts = (ROOT / "src" / "nmm_hri" / "speech" / "tts.py").read_text()
    hinted = re.findall(r'MissingExtraError\("piper[^"]*",\s*"([^"]+)"\)', tts)
    assert hinted and set(hinted) <= extras, hinted


def test_the_readme_says_piper_is_gpl_and_optional() -> None:
    readme = (ROOT / "README.md").read_text()
    assert "tts-gpl" in readme and "GPL-3.0" in readme
