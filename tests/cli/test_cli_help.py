"""Every command line's parser, walked: every option, positional and subcommand of hexa-sim,
hexa-autopilot, hexa-gcs and hexa-fleet has a help text; the one ``main()`` wrapper
(contracts/cli_main.py) maps what a command raises onto the exit-code convention."""
from __future__ import annotations

import argparse

import pytest

from autopilot import cli as autopilot_cli
from contracts.cli_main import ArgumentParser, RunFailure, run_main
from contracts.config_error import ConfigError
from fleet import cli as fleet_cli
from gcs import cli as gcs_cli
from simulator import cli as sim_cli

PARSERS = {"hexa-sim": sim_cli._parser, "hexa-autopilot": autopilot_cli._parser, "hexa-gcs": gcs_cli.parser,
           "hexa-fleet": fleet_cli.parser}


def _walk(parser: argparse.ArgumentParser, path: str):
    """(where, action) of every action of ``parser`` and its subparsers; subcommands as
    (where, the pseudo-action that carries their help in the parent's listing)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield f"{path} {name}", helps.get(name)
                yield from _walk(sub, f"{path} {name}")
        elif not isinstance(action, argparse._HelpAction):
            yield f"{path} {'/'.join(action.option_strings) or action.dest}", action


@pytest.mark.parametrize("prog", PARSERS)
def test_every_option_and_subcommand_has_help(prog):
    walked = list(_walk(PARSERS[prog](), prog))
    assert len(walked) > 5
    missing = [where for where, action in walked if action is None or not (action.help or "").strip()]
    assert missing == [], f"no help text: {missing}"


def test_the_walk_finds_an_option_without_help():
    p = argparse.ArgumentParser(prog="x")
    sub = p.add_subparsers()
    sub.add_parser("quiet").add_argument("--loud")
    assert [w for w, a in _walk(p, "x") if a is None or not a.help] == ["x quiet", "x quiet --loud"]


def test_params_are_subcommands_with_their_arguments():
    p = gcs_cli.parser()
    a = p.parse_args(["params", "set", "TRIG_LAMBDA", "0.5"])
    assert (a.action, a.name, a.value) == ("set", "TRIG_LAMBDA", "0.5")
    assert p.parse_args(["params", "get", "X"]).name == "X"


def test_fleet_and_gcs_help_end_with_examples():
    for parser, cmd in ((fleet_cli.parser(), "hexa-fleet"), (gcs_cli.parser(), "hexa-gcs")):
        text = parser.format_help()
        examples = [line for line in text.splitlines() if line.startswith(f"  .venv/bin/{cmd} ")]
        assert 4 <= len(examples) <= 6, text
        assert "exit codes" in text


def test_sim_help_states_every_default():
    p = sim_cli._parser()
    text = p.format_help()
    for action in p._actions:
        if action.default not in (None, False, [], argparse.SUPPRESS):
            assert "default" in sim_cli._Formatter("hexa-sim")._get_help_string(action), action.dest
    assert "(default: 0.001)" in text and "(default: 4560)" in text


def _raises(exc):
    def run(argv):
        raise exc
    return run


@pytest.mark.parametrize("run, code, line", [
    (lambda argv: 0, 0, None),
    (lambda argv: None, 0, None),
    (lambda argv: 1, 1, None),
    (_raises(ConfigError("--set X=1: unknown parameter X")), 2, "prog: --set X=1: unknown parameter X"),
    (_raises(ConfigError("prog: already named")), 2, "prog: already named"),
    (_raises(RunFailure("vehicle 2 lost")), 1, "prog: vehicle 2 lost"),
    (_raises(KeyboardInterrupt()), 130, "prog: interrupted"),
    (_raises(BrokenPipeError()), 0, None),
])
def test_run_main_exit_codes(capsys, run, code, line):
    assert run_main("prog", run, [], sigterm=False) == code
    err = capsys.readouterr().err
    assert err == ("" if line is None else line + "\n")


def test_run_main_extra_failures_and_user_errors(capsys):
    assert run_main("p", _raises(RuntimeError("died")), [], failures=(RuntimeError,), sigterm=False) == 1
    assert run_main("p", _raises(FileNotFoundError(2, "No such file", "x.yaml")), [], user_errors=(OSError,),
                    sigterm=False) == 2
    assert capsys.readouterr().err.splitlines() == ["p: died", "p: No such file: x.yaml"]
    with pytest.raises(ValueError):                      # anything else is a bug: its traceback shows
        run_main("p", _raises(ValueError("bug")), [], sigterm=False)


def test_a_mistyped_choice_suggests_the_nearest(capsys):
    assert gcs_cli.main(["params", "lst"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hexa-gcs: params: argument ACTION: invalid choice: 'lst'") and "(did you mean list?)" in err


def test_a_bad_argument_is_one_line_naming_the_subcommand(capsys):
    p = ArgumentParser(prog="tool")
    p.add_subparsers(dest="c", parser_class=ArgumentParser).add_parser("go").add_argument("n")
    assert run_main("tool", lambda argv: p.parse_args(argv) and 0, ["go"], sigterm=False) == 2
    assert capsys.readouterr().err == ("tool: go: the following arguments are required: n "
                                       "(see tool go --help)\n")


@pytest.mark.parametrize("prog, main", [("hexa-sim", sim_cli.main), ("hexa-autopilot", autopilot_cli.main),
                                        ("hexa-gcs", gcs_cli.main), ("hexa-fleet", fleet_cli.main)])
def test_every_cli_answers_a_bad_argument_with_exit_2_and_one_line(capsys, prog, main):
    assert main(["--no-such-option"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{prog}: ") and f"(see {prog} --help)" in err, err
