"""The farm's pieces that need no farm: a labgrid pool as a campaign target, and the refusals made before any
coordinator is asked."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hil.campaign.farm import farm_executor
from hil.campaign.spec import spec_from_dict
from hil.errors import ConfigError
from hil.farm.pool import pool_targets


def test_labgrid_targets_are_one_pool_not_an_axis():
    assert pool_targets(["labgrid:mega-1", "labgrid:mega-0"]) == ["labgrid:mega-0,mega-1"]
    assert pool_targets(["labgrid:mega-0", "labgrid:*"]) == ["labgrid:*"]
    assert pool_targets(["sim", "host"]) == ["sim", "host"]
    with pytest.raises(ConfigError, match="names no place"):
        pool_targets(["labgrid:"])


def test_a_pool_run_id_does_not_depend_on_the_order_of_its_places():
    def runs(targets):
        spec = spec_from_dict({"campaign": {"target": targets, "seeds": "0..2", "controller": ["ah2"],
                                            "duration_s": 2.0}})
        return spec.expand()

    a, b = runs(["labgrid:mega-0", "labgrid:mega-1"]), runs(["labgrid:mega-1", "labgrid:mega-0"])
    assert [r.run_id for r in a] == [r.run_id for r in b] and len(a) == 3
    assert all(r.target == "labgrid:mega-0,mega-1" and r.firmware == "" for r in a)


def test_a_farm_campaign_mixed_with_other_targets_is_refused_before_any_coordinator():
    spec = spec_from_dict({"campaign": {"target": ["reference", "labgrid:*"], "seeds": "0", "controller": ["ah2"],
                                        "duration_s": 2.0}})
    with pytest.raises(ConfigError, match="only on its places"):
        farm_executor(spec.expand(), coordinator="127.0.0.1:1")
    assert farm_executor(spec_from_dict({"campaign": {"seeds": "0"}}).expand()) is None


def test_a_target_naming_no_place_is_one_line_exit_2():
    out = subprocess.run([sys.executable, "-m", "hil", "run", "--target", "labgrid:", "--duration", "1", "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "names no single place" in lines[0]
