"""The 0.1 module paths and names: importable for one release, each with a DeprecationWarning."""

from __future__ import annotations

import importlib
import sys

import pytest

from leadscrew._moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_module_path_warns_and_is_the_new_module(old):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=MOVED[old].replace(".", r"\.")):
        module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])


@pytest.mark.parametrize(("module", "old", "new"), [
    ("leadscrew.loci", "sweep", "eigenvalue_loci"),
    ("leadscrew.loci", "EigenSweep", "EigenvalueLoci"),
])
def test_old_names_warn_and_are_the_new_objects(module, old, new):
    mod = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=new):
        obj = getattr(mod, old)
    assert obj is getattr(mod, new)


def test_siso_channel_is_now_a_method_of_the_linear_model():
    import leadscrew.locus as locus
    from leadscrew import get_model

    lin = get_model("threads").linearize()
    with pytest.warns(DeprecationWarning, match="LinearModel.channel"):
        siso = locus.siso_channel
    assert siso(lin, "theta_i", "x").dcgain() == pytest.approx(lin.channel("theta_i", "x").dcgain())


def test_front_doors_are_importable_from_the_package():
    import leadscrew

    for name in ("simulate", "stability_map", "eigenvalue_loci", "unstable_intervals", "parameter_loop",
                 "optimize_damping", "design_report"):
        assert callable(getattr(leadscrew, name))
    with pytest.raises(AttributeError):
        leadscrew.no_such_name  # noqa: B018
