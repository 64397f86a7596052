import argparse
import importlib

from assemblybench.cli import COMMANDS, STAGE_MODULES, build_parser


def test_every_subcommand_is_owned_by_the_module_the_cli_names():
    for module in STAGE_MODULES:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).register(sub)
        for command in sub.choices:
            assert COMMANDS.get(command) == module.rsplit(".", 1)[1], f"{command} of {module} is not in cli.COMMANDS"
    assert set(build_parser().parse_args(["dataset", "--config", "{}", "--out", "x"]).__dict__) >= {"config", "out"}


def test_every_subcommand_takes_a_log_file():
    # the rules pass `--log {log}` to every command; the stage logs through assemblybench.logs
    for module in STAGE_MODULES:
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(module).register(sub)
        for command, parser in sub.choices.items():
            assert "--log" in parser._option_string_actions, f"{command} takes no --log"
