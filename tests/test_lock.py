"""requirements/lock.txt pins every dependency that pyproject.toml names (the runtime ones and
those of the extras the lock is compiled with) to one version inside its range, and the lock
is the one `pip-compile` writes from [tool.pip-tools]."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
LOCK = ROOT / PYPROJECT["tool"]["pip-tools"]["output-file"]


def _pins() -> dict[str, Version]:
    pins: dict[str, Version] = {}
    for number, line in enumerate(LOCK.read_text().splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        match = re.fullmatch(r"([A-Za-z0-9._-]+)==(\S+)", line)
        assert match, f"{LOCK.name}:{number}: not a 'name==version' pin: {line!r}"
        pins[canonicalize_name(match[1])] = Version(match[2])
    return pins


def _locked_requirements() -> list[Requirement]:
    project = PYPROJECT["project"]
    names = list(project["dependencies"])
    for extra in PYPROJECT["tool"]["pip-tools"]["extra"]:
        names += project["optional-dependencies"][extra]
    return [Requirement(name) for name in names]


@pytest.mark.parametrize("requirement", _locked_requirements(), ids=str)
def test_every_dependency_is_pinned_within_its_range(requirement):
    pins = _pins()
    name = canonicalize_name(requirement.name)
    assert name in pins, f"{requirement} is not pinned in {LOCK.name}: run pip-compile"
    assert requirement.specifier.contains(pins[name], prereleases=True), (
        f"{LOCK.name} pins {name}=={pins[name]}, outside {requirement}: run pip-compile"
    )


def test_lock_pins_the_cpu_build_of_torch():
    torch = _pins()[canonicalize_name("torch")]
    assert torch.public == "2.13.0" and torch.local == "cpu"


def test_lock_is_compiled_with_the_projects_options():
    header = LOCK.read_text()
    options = PYPROJECT["tool"]["pip-tools"]
    for extra in options["extra"]:
        assert f"--extra={extra}" in header
    for constraint in options["constraint"]:
        assert f"--constraint={constraint}" in header
    assert not re.search(r"^--(extra-)?index-url|^--find-links", header, re.MULTILINE), (
        "the lock names this machine's package indexes"
    )
