"""The `bmc design` subcommand's parser."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from bmc.cli.design import add_design_parser


def test_parser():
    parser = argparse.ArgumentParser(prog="bmc")
    add_design_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["design", "env.toml", "--out", "spec.toml"])
    assert (args.envelope, args.out) == (Path("env.toml"), Path("spec.toml"))
    assert args.command == "design"
    with pytest.raises(SystemExit):
        parser.parse_args(["design", "env.toml"])  # --out is required
