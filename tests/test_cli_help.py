"""Every --help shows its command's docstring and each parameter's help word for word (no markup eaten)."""

import inspect

import click
import pytest
import typer
from typer.testing import CliRunner

from granframe.cli import app

runner = CliRunner()
COMMAND = typer.main.get_command(app)


def _words(text: str) -> str:
    return " ".join(text.split())


@pytest.mark.parametrize("name", sorted(COMMAND.commands))
def test_help_shows_the_docstring_and_every_parameter_help(name):
    command = COMMAND.commands[name]
    res = runner.invoke(app, [name, "--help"], terminal_width=100)
    assert res.exit_code == 0, res.output
    shown = _words(res.output)
    assert _words(inspect.getdoc(command.callback)) in shown
    for param in command.params:
        if isinstance(param, (click.Option, click.Argument)) and getattr(param, "help", None):
            assert _words(param.help) in shown, param.name


def test_square_brackets_survive():
    res = runner.invoke(app, ["sweep", "--help"], terminal_width=100)
    assert "Base config plus a [sweep] table." in _words(res.output)
