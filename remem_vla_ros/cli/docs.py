# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""README.md parameter tables, generated from the node schemas between marker comments."""
from __future__ import annotations

from pathlib import Path
import re
import sys


def _tables() -> dict[str, str]:
    from remem_vla_ros.ros import mock_arm_node, policy_node, sim_scene_node
    from remem_vla_ros.ros.parameters import parameters_markdown
    return {m.NODE_NAME: parameters_markdown(m.PARAMETERS)
            for m in (mock_arm_node, policy_node, sim_scene_node)}


def render(text: str) -> str:
    """``text`` with every ``<!-- parameters:NODE -->...<!-- /parameters -->`` block renewed."""
    tables = _tables()

    def block(match: re.Match) -> str:
        name = match.group(1)
        return f'<!-- parameters:{name} -->\n{tables[name]}\n<!-- /parameters -->'

    return re.sub(r'<!-- parameters:(\w+) -->.*?<!-- /parameters -->', block, text, flags=re.S)


def readme_is_current(path: Path) -> bool:
    text = Path(path).read_text()
    return render(text) == text


def update_readme(path: str, check: bool = False) -> int:
    target = Path(path)
    text = target.read_text()
    new = render(text)
    if check:
        if new != text:
            print(f'{path} is out of date: run `make docs`', file=sys.stderr)
            return 1
        return 0
    target.write_text(new)
    return 0
