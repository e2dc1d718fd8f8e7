"""The method registry: names, lazy imports, errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bcnav_pipeline.policies import MethodSpec, UnknownMethodError, get_method, method_names, register_method


def test_registered_methods():
    assert set(method_names()) >= {"bc", "bc_human_only", "bojarski", "pfeiffer"}
    assert get_method("bc").data_rate == "decision"
    assert get_method("pfeiffer").data_rate == "control"
    assert get_method("bc_human_only").pretrained is False and get_method("bc_human_only").init_from is None
    assert get_method("bc").init_from == "bc"
    separate = get_method("bc_separate")
    assert separate.pretrained is True and separate.init_from == "bc_separate"


def test_bc_joins_the_channels_and_bc_separate_keeps_the_branches():
    from bcnav_pipeline.config import Params

    params = Params()
    bc, separate = (get_method(m).config_cls().from_params(params) for m in ("bc", "bc_separate"))
    assert bc.joint_channels is True and separate.joint_channels is False
    assert {k: v for k, v in bc.to_dict().items() if k != "joint_channels"} == \
        {k: v for k, v in separate.to_dict().items() if k != "joint_channels"}


def test_unknown_method_lists_the_known_ones():
    with pytest.raises(UnknownMethodError, match=r"unknown method 'bcc'; registered methods: \["):
        get_method("bcc")


def test_registering_a_name_twice_is_an_error():
    spec = get_method("bc")
    register_method(spec)  # same spec again: fine
    with pytest.raises(ValueError, match="already registered"):
        register_method(MethodSpec(**{**spec.__dict__, "description": "other"}))


def test_listing_methods_does_not_import_torch():
    code = (
        "import sys; from bcnav_pipeline.policies import method_names, get_method; "
        "method_names(); get_method('bc').config_cls(); print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
