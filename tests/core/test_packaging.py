"""Packaging: the licence file matches pyproject.toml; GPL code only in an optional extra that
says so; classifiers that match the licence and the supported Pythons."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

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


def _supported_minors() -> list[str]:
    """The 3.x versions requires-python admits (">=3.11,<3.13" -> ["3.11", "3.12"])."""
    spec = _pyproject()["project"]["requires-python"]
    low = re.search(r">=\s*3\.(\d+)", spec)
    high = re.search(r"<\s*3\.(\d+)", spec)
    assert low and high, spec
    return [f"3.{m}" for m in range(int(low.group(1)), int(high.group(1)))]


def test_the_classifiers_match_the_licence_and_the_supported_pythons() -> None:
    classifiers = _pyproject()["project"]["classifiers"]
    assert "License :: OSI Approved :: MIT License" in classifiers
    listed = sorted(c.rsplit(" :: ", 1)[1] for c in classifiers
                    if re.fullmatch(r"Programming Language :: Python :: 3\.\d+", c))
    assert listed == _supported_minors()
    assert "Typing :: Typed" in classifiers
    assert (ROOT / "src" / "nmm_hri" / "py.typed").exists()


def test_the_classifiers_are_known_to_pypi() -> None:
    trove = pytest.importorskip("trove_classifiers")  # not a dependency: checked where present
    unknown = set(_pyproject()["project"]["classifiers"]) - set(trove.classifiers)
    assert not unknown, unknown


def test_make_install_still_uses_python_3_11() -> None:
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^PYTHON \?= python3\.11$", makefile, re.M)
    assert "3.11" in _supported_minors()
