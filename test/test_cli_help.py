# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Every ``remem-vla`` subcommand's --help, and bag2dataset's and train's (their own parsers),
renders as a user reads it."""
import argparse

import pytest

from remem_vla_ros.cli import bag2dataset, train
from remem_vla_ros.cli.main import build_parser


def _parsers(parser, name='remem-vla'):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f'{name} {sub_name}')


PARSERS = [*_parsers(build_parser()), ('bag2dataset', bag2dataset.build_parser()),
           ('train', train.build_parser())]


@pytest.mark.parametrize('name,parser', PARSERS,
                         ids=lambda value: value if isinstance(value, str) else '')
def test_help_has_no_unformatted_percent_signs(name, parser):
    # argparse %-formats the help strings but prints descriptions as written, so a '%%' meant
    # for a help string shows as '%%' in a description.
    text = parser.format_help()
    assert '%%' not in text, name
