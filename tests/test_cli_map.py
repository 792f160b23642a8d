"""The ``map`` and ``study`` commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from leadscrew import Drive, criteria


def test_map_json_and_data(cli, tmp_path):
    data, fig = tmp_path / "m.npz", tmp_path / "m.png"
    code, out, _ = cli("map", "--x", "kc:1e5:1e8:80:log", "--y", "mu:0:0.3:60", "--set", "c=0",
                       "--set", "cc=0", "--json", "--data", str(data), "-o", str(fig))
    assert code == 0
    summary = json.loads(out)
    assert summary["x"] == "kc" and summary["y"] == "mu" and summary["shape"] == [60, 80]
    assert summary["wall_s"] > 0
    with np.load(data) as f:
        assert set(f.files) >= {"x", "y", "verdict", "abscissa"}
        assert f["verdict"].shape == (60, 80) and f["x"][0] == pytest.approx(1e5)
        assert summary["unstable_fraction"] == pytest.approx(np.mean(f["verdict"] == 2))
        # closed form (7.25): at mu = 0.2 the row is unstable exactly inside flutter_kc
        row = int(np.argmin(np.abs(f["y"] - 0.2)))
        lo, hi = criteria.flutter_kc(Drive(m=5.0, mu=float(f["y"][row])))
        inside = (f["x"] > lo) & (f["x"] < hi)
        assert np.array_equal(f["verdict"][row] == 2, inside)
    assert fig.stat().st_size > 1000


@pytest.mark.parametrize("argv", [
    ("--x", "kc:1e8:1e5:10:log", "--y", "mu:0:0.3:10"),  # inverted range
    ("--x", "kcc:1e5:1e8:10:log", "--y", "mu:0:0.3:10"),  # unknown name
    ("--x", "kc:1e5:1e8:10:log", "--y", "k1:1e5:1e8:10"),  # not a parameter of the threads model
    ("--x", "kc:1e5:1e8", "--y", "mu:0:0.3:10"),  # malformed spec
])
def test_map_bad_specs_exit_2(cli, argv):
    code, out, err = cli("map", *argv, "--json")
    assert code == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err


def test_study_list_and_unknown(cli, monkeypatch, tmp_path):
    code, out, _ = cli("study", "--list")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert {"fig7_01", "fig7_03", "fig7_05", "fig7_07", "fig7_17", "fig7_18"} <= set(names)
    assert "Fig. 7.1:" in out
    code, _, err = cli("study", "fig7_1")
    assert code == 2 and "unknown study" in err and "did you mean" in err
    monkeypatch.setenv("LEADSCREW_STUDIES", str(tmp_path / "missing"))
    code, _, err = cli("study", "--list")
    assert code == 2 and "LEADSCREW_STUDIES" in err


def test_study_from_a_plain_install(cli, tmp_path, monkeypatch):
    # a non-editable install has no studies beside the package: found in ./studies, else one line
    import leadscrew

    repo = Path(leadscrew.__file__).resolve().parents[2]
    monkeypatch.delenv("LEADSCREW_STUDIES", raising=False)
    monkeypatch.setattr(leadscrew, "__file__", str(tmp_path / "site-packages" / "leadscrew" / "__init__.py"))
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("study", "--list")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "not installed with the package" in err and "LEADSCREW_STUDIES" in err
    monkeypatch.chdir(repo)
    code, out, _ = cli("study", "--list")
    assert code == 0 and "fig7_01" in out


def test_study_runs_fig7_03(cli, tmp_path):
    # physics.rst, checks: m = 15, G0 = 0 at mu = 0.1784; flutter onset at mu = 0.218 near 9.66e5 N/m
    code, out, _ = cli("study", "fig7_03", "--out", str(tmp_path), "--json")
    assert code == 0
    result = json.loads(out[out.index("{"):])
    assert result["mu_G0_zero"] == pytest.approx(0.1784, abs=1e-4)
    assert result["flutter_onset_kc_mu_0.218"] == pytest.approx(9.66e5, rel=1e-3)
    assert (tmp_path / "fig7_03_map_m15.png").exists()


def _legend_labels(handle) -> list[str]:
    return [t.get_text() for t in handle.axes.flat[0].get_legend().get_texts()]


@pytest.mark.parametrize("style", ["bw", "hatch", "mechanism"])
def test_map_keys_every_colour_and_line(style):
    # issue 17, item 6: a key for every colour and line, the bw style included
    from leadscrew.maps import stability_map

    result = stability_map("threads", ("kc", np.geomspace(1e5, 1e8, 40)), ("mu", np.linspace(0.0, 0.4, 30)))
    labels = _legend_labels(result.plot(style=style))
    assert "stability boundary" in labels and r"$\mu = \tan\lambda$" in labels
    if style == "bw":
        assert labels[:2] == ["stable", "unstable"]
    else:
        assert any(label.startswith("mode coupling") for label in labels)
    assert not any(label.startswith(("growth rate", "design point")) for label in labels)


def test_map_growth_rate_contours_and_design_point():
    from matplotlib.contour import ContourSet

    from leadscrew.maps import stability_map

    result = stability_map("threads", ("kc", np.geomspace(1e5, 1e8, 40)), ("mu", np.linspace(0.0, 0.4, 30)))
    h = result.plot(style="bw", contours=[-50.0, 100.0, 400.0], design=True)
    labels = _legend_labels(h)
    assert r"growth rate $\max\,\mathrm{Re}\,\lambda$ [1/s]" in labels
    assert "design point (kc = 2e+07, mu = 0.218)" in labels
    rates = [a for a in h.lines if isinstance(a, ContourSet) and list(a.levels) == [-50.0, 100.0, 400.0]]
    assert len(rates) == 1 and [t.get_text() for t in rates[0].labelTexts] != []
    star = next(a for a in h.lines if getattr(a, "get_marker", lambda: None)() == "*")
    assert star.get_xydata().tolist() == [[2e7, 0.218]]
    assert len(result.plot(contours=4).lines) == len(result.plot().lines) + 1
    outside = stability_map("threads", ("kc", np.geomspace(1e5, 1e6, 10)), ("mu", np.linspace(0.0, 0.4, 8)))
    assert _legend_labels(outside.plot(design=True))[-1].endswith("outside the map")


def test_map_grid_bw_has_one_legend():
    from leadscrew.maps import stability_map
    from leadscrew.plotting.maps import plot_map_grid

    m = stability_map("threads", ("kc", np.geomspace(1e5, 1e8, 20)), ("mu", np.linspace(0.0, 0.4, 15)))
    h = plot_map_grid([[m, m], [m, m]], style="bw")
    assert [ax.get_legend() is not None for ax in h.axes.flat] == [True, False, False, False]


def test_map_cli_contours_and_design_star(cli, tmp_path, monkeypatch):
    from leadscrew.maps import StabilityMap

    calls = []
    plot = StabilityMap.plot
    monkeypatch.setattr(StabilityMap, "plot", lambda self, *a, **kw: calls.append(kw) or plot(self, *a, **kw))
    fig = tmp_path / "m.png"
    base = ("map", "--x", "kc:1e5:1e8:30:log", "--y", "mu:0:0.3:20", "-o", str(fig))
    for option, contours in ((), False), (("--contours",), True), (("--contours", "5"), 5), \
            (("--contours=-100,0,250",), [-100.0, 0.0, 250.0]):
        code, _, err = cli(*base, *option)
        assert code == 0, err
        assert calls[-1]["contours"] == contours and calls[-1]["design"] is True
    assert fig.stat().st_size > 1000
    for bad in ("0", "1,x", "nan"):
        code, out, err = cli(*base, f"--contours={bad}")
        assert code == 2 and out == "" and err.startswith("leadscrew: error: --contours")
