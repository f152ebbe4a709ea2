# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""The bag2dataset profile (defaults = config file, overrides, errors) and the grid sync."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from remem_vla_ros.bag.profile import ProfileError, load_profile, profile_defaults
from remem_vla_ros.bag.sync import longest_fresh_run, make_grid, select

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'bag2dataset'


def test_the_config_file_spells_out_the_defaults():
    assert yaml.safe_load((CONFIG / 'ur5_robotiq_realsense.yaml').read_text()) == \
        profile_defaults()
    assert load_profile(CONFIG / 'ur5_robotiq_realsense.yaml') == load_profile()
    assert load_profile().camera_names == ('wrist', 'third_person')


def test_overrides_and_their_errors(tmp_path):
    p = load_profile(overrides={'cameras': {'left': {'topic': '/left/image'}}, 'fps': 15.0,
                                'gripper': {'joint': None, 'command_topic': '/g'}})
    assert p.camera_names == ('left',) and p.fps == 15.0 and p.gripper.command_topic == '/g'
    with pytest.raises(ProfileError, match='unknown field.*fsp'):
        load_profile(overrides={'fsp': 10})
    with pytest.raises(ProfileError, match='on_stale must be one of'):
        load_profile(overrides={'on_stale': 'ignore'})
    with pytest.raises(ProfileError, match='exactly one of joint or command_topic'):
        load_profile(overrides={'gripper': {'command_topic': '/g', 'joint': 'j'}})
    with pytest.raises(ProfileError, match="intervention_topic must be absolute or null, got "
                       "'intervention'"):
        load_profile(overrides={'intervention_topic': 'intervention'})
    assert load_profile(overrides={'intervention_topic': None}).intervention_topic is None
    (tmp_path / 'bad.yaml').write_text('cameras: [\n')
    with pytest.raises(ProfileError, match='not valid YAML'):
        load_profile(tmp_path / 'bad.yaml')


def test_grid_and_latest_at_or_before():
    grid = make_grid([100, 0], [1_000_000_000, 2_000_000_000], fps=10.0)
    assert grid[0] == 100 and len(grid) == 10 and np.all(np.diff(grid) == 100_000_000)
    stamps = np.array([0, 100, 250_000_100, 250_000_200])
    sel = select(stamps, grid)
    # Grid 100 -> the message stamped 100 (at, not after); 200_000_100 -> still 100.
    assert sel.index[:4].tolist() == [1, 1, 1, 3]
    assert sel.age_s[1] == pytest.approx(0.1)
    assert select(np.array([500]), np.array([400])).index[0] == -1   # never the future


def test_longest_fresh_run():
    stale = np.array([0, 0, 1, 0, 0, 0, 1, 1, 0], dtype=bool)
    assert longest_fresh_run(stale) == (3, 6)
    assert longest_fresh_run(np.ones(3, dtype=bool)) == (0, 0)
