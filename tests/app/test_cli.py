"""The `chronoenv` command's help: every command listed, every default shown; `python -m
chronoenv` runs it."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from chronoenv.app.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = ("demo", "reproduce", "compare", "fetch", "world", "forecast", "train")


def help_of(capsys, *args: str) -> str:
    with pytest.raises(SystemExit) as done:
        main([*args, "--help"])
    assert done.value.code == 0
    return capsys.readouterr().out


def test_the_top_help_lists_every_command(capsys):
    text = help_of(capsys)
    for name in COMMANDS:
        assert f"\n    {name}" in text


def command_parser(name: str) -> argparse.ArgumentParser:
    """The parser of one command (train's needs stable-baselines3)."""
    if name == "train":
        pytest.importorskip("stable_baselines3")
    parser = build_parser([name])
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return commands.choices[name]


@pytest.mark.parametrize("name", COMMANDS)
def test_every_option_with_a_default_shows_it(name):
    sub = command_parser(name)
    formatter = sub._get_formatter()
    for action in sub._actions:
        if not action.option_strings or action.default in (None, argparse.SUPPRESS):
            continue
        if action.default is False:
            continue
        text = formatter._get_help_string(action) % {"default": action.default}
        assert "default" in text, f"{name} {action.option_strings[0]}: {text!r}"


@pytest.mark.parametrize("name", COMMANDS)
def test_every_option_says_what_it_does(name):
    undocumented = [a.dest for a in command_parser(name)._actions if not a.help]
    assert undocumented == [], name


def test_python_m_chronoenv_runs_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "chronoenv", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "compare" in done.stdout


def test_reproduce_offers_its_scenarios_and_other_commands_do_not_load_it(capsys):
    from chronoenv.app.reproduce import ALL, SCENARIOS

    assert f"{{{','.join((*SCENARIOS, ALL))}}}" in help_of(capsys, "reproduce")
    probe = (
        "import sys; from chronoenv.app.cli import build_parser; build_parser(sys.argv[1:]); "
        "print(sorted(m for m in sys.modules"
        " if m.startswith(('chronoenv.app.reproduce', 'sklearn'))))"
    )
    for command in ("fetch", "compare", "demo"):
        done = subprocess.run(
            [sys.executable, "-c", probe, command],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        assert done.stdout.strip() == "[]", command


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--weeks", "0"], "--weeks must be at least 1 training week, got 0"),
        (
            ["--weeks", "51"],
            "--weeks must be at most 50 training weeks (the demo tests on the 2 after them), "
            "got 51",
        ),
        (["--seed", "-1"], "--seed must be a non-negative integer, got -1"),
        (
            ["--models", " , "],
            "--models names no model (' , '): give comma-separated names, or leave --models "
            "out for every model",
        ),
    ],
)
def test_demo_options_that_cannot_run_name_the_option(capsys, argv, message):
    assert main(["demo", *argv]) == 2
    assert capsys.readouterr().err == f"chronoenv demo: error: {message}\n"


@pytest.mark.parametrize(("readme", "message"), [(None, "No such file"), ("no markers", "markers")])
def test_a_readme_that_cannot_take_the_table_stops_reproduce_before_the_run(
    tmp_path, capsys, readme, message
):
    path = tmp_path / "README.md"
    if readme is not None:
        path.write_text(readme, encoding="utf-8")
    out = tmp_path / "out"
    argv = ["reproduce", "door", "--data", str(tmp_path), "--out", str(out), "--readme", str(path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("chronoenv reproduce: error: --readme: ") and message in err, err
    assert not out.exists()


def test_argparse_and_sys_argv_live_only_in_the_command_line_module():
    # The library layers take plain Python arguments: none parses options or sys.argv.
    found = [
        f"{path.relative_to(ROOT)}: {word}"
        for package in ("chronoenv", "planners", "predictors")
        for path in sorted((ROOT / package).rglob("*.py"))
        if path != ROOT / "chronoenv" / "app" / "cli.py"
        for word in ("argparse", "sys.argv")
        if word in path.read_text(encoding="utf-8")
    ]
    assert found == []


def test_every_command_takes_debug_before_or_after_it():
    for name in COMMANDS:
        if name == "train":
            pytest.importorskip("stable_baselines3")
        argv = {
            "reproduce": ["door"],
            "train": ["chronoenv/TopoNav-v0"],
            "world": ["check", "PATH"],
            "forecast": ["--world", "PATH", "--out", "FILE.csv"],
        }.get(name, [])
        parser = build_parser([name])
        assert parser.parse_args(["--debug", name, *argv]).debug is True
        assert parser.parse_args([name, *argv, "--debug"]).debug is True
        assert parser.parse_args([name, *argv]).debug is False


@pytest.mark.parametrize(
    ("command", "absent"),
    [
        (["demo"], "every model"),
        (["compare", "--out", "unused"], "the preset's models (--models static compares"),
    ],
)
def test_models_naming_none_is_refused_alike_by_each_command(capsys, command, absent):
    assert main([*command, "--models", ","]) == 2
    error = capsys.readouterr().err
    leave_out = f"give comma-separated names, or leave --models out for {absent}"
    assert f"--models names no model (','): {leave_out}" in error
