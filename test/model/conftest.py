# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""Fixtures of the model tests."""
import pytest


@pytest.fixture(params=['tiny', 'tiny-qwen3vl'])
def backbone_preset(request) -> str:
    return request.param
