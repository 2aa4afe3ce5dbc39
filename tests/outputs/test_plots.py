"""``auv-mj plot`` and ``compare --plot``: the figures of run/compare and sweep outputs."""

from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pytest

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.outputs.palette import controller_color
from auv_mj.outputs.plots import (
    RUN_FIGURES,
    SWEEP_FIGURES,
    parse_formats,
    run_figures,
    sweep_figures,
    thin,
)

REPO = Path(__file__).resolve().parents[2]
NOMINAL = REPO / "scenarios" / "paper_nominal.yaml"
QUICK = REPO / "scenarios" / "quick_pid.yaml"
UNIT = re.compile(r"\[[^\]]+\]")


@pytest.fixture(scope="module")
def compare_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plots") / "cmp"
    assert main(["compare", str(NOMINAL), "--out", str(out), "--duration", "2", "--no-rrd",
                 "--quiet", "--plot"]) == EXIT_OK
    return out


def test_compare_plot_writes_every_figure(compare_out):
    for stem in RUN_FIGURES:
        path = compare_out / "figures" / f"{stem}.png"
        assert path.is_file() and path.stat().st_size > 5000, stem


def test_plot_command_writes_every_figure_in_the_vector_formats(compare_out, tmp_path, capsys):
    out = tmp_path / "figs"                 # PNG: see test_compare_plot_writes_every_figure
    assert main(["plot", str(compare_out), "--out", str(out), "--format", "svg, pdf"]) \
        == EXIT_OK
    printed = capsys.readouterr().out.split()
    want = {f"{stem}.{fmt}" for stem in RUN_FIGURES for fmt in ("svg", "pdf")} | {"run_card.md"}
    assert {p.name for p in out.iterdir()} == want
    assert {Path(p).name for p in printed} == want
    assert all((out / name).stat().st_size > 0 for name in want)


def test_every_axes_has_units_and_one_line_per_controller_plus_bounds(compare_out):
    with mpl.rc_context():
        figs = run_figures(compare_out)
    assert set(figs) == set(RUN_FIGURES)
    n = 2                                   # ppc_nn and nppofc, both estimate nu
    expected = {"tracking_error": n + 2, "tracking_error_steady": n + 2,
                "normalised_error": n + 2, "thrust": 2 * n + 2, "velocity": 2 * n,
                "path_3d": n + 1}
    for stem, fig in figs.items():
        axes = fig.get_axes()
        assert len(axes) == (2 if stem == "path_3d" else 6), stem
        for ax in axes:
            labels = [ax.get_xlabel(), ax.get_ylabel()]
            if stem == "path_3d":
                labels.append(ax.get_zlabel())
            for label in labels:
                assert UNIT.search(label), f"{stem}: axis label {label!r} has no unit"
            assert len(ax.get_lines()) == expected[stem], stem
        legend = fig.legends[0]
        texts = [t.get_text() for t in legend.get_texts()]
        assert any("ppc_nn" in t for t in texts) and any("nppofc" in t for t in texts)
    # the controllers' colours are the recording's
    lines = figs["tracking_error"].get_axes()[0].get_lines()
    assert mpl.colors.to_rgb(lines[0].get_color()) == pytest.approx(controller_color(0))
    assert mpl.colors.to_rgb(lines[1].get_color()) == pytest.approx(controller_color(1))


def test_normalised_error_is_the_error_over_eta_of_the_scenario(compare_out):
    figs = run_figures(compare_out)
    with np.load(compare_out / "ppc_nn.npz") as z:
        t, e = z["t"], z["q"] - z["q_ref"]
    eta0 = np.array([1.0, 1, 1, 1, 1, 2])
    eta_inf = np.array([0.002] * 3 + [0.02] * 3)
    eta = (eta0 - eta_inf) * np.exp(-0.2 * t[:, None]) + eta_inf   # eq. (2), rate 0.2
    for i, ax in enumerate(figs["normalised_error"].get_axes()):
        line = ax.get_lines()[0]                                     # ppc_nn, drawn first
        x, y = line.get_xdata(), line.get_ydata()
        k = np.searchsorted(t, x)
        np.testing.assert_allclose(y, e[k, i] / eta[k, i], rtol=1e-12)
        bounds = sorted(float(b.get_ydata()[0]) for b in ax.get_lines()[2:])
        assert bounds == pytest.approx(sorted([[-10, 15], [-10, 15], [-10, 15], [-0.3, 0.3],
                                               [-0.3, 0.3], [-0.5, 0.5]][i]))


def test_formats_are_parsed_and_checked():
    assert parse_formats("png,svg,pdf") == ["png", "svg", "pdf"]
    assert parse_formats(" PDF, .png,pdf") == ["pdf", "png"]
    with pytest.raises(ValueError, match="png, svg, pdf"):
        parse_formats("png,gif")


def test_thinning_keeps_every_peak():
    t = np.arange(100_000) * 1e-3
    y = np.sin(t)
    y[54_321] = 50.0
    y[77_777] = -40.0
    tt, yy = thin(t, y, 1000)
    assert len(tt) <= 2000 and yy.max() == 50.0 and yy.min() == -40.0
    assert tt[0] == 0.0 and tt[-1] == t[-1] and np.all(np.diff(tt) > 0)


def test_sweep_output_gives_box_plots_per_controller_and_dof(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", str(QUICK), "--out", str(out), "--seeds", "0:3", "--duration", "0.2",
                 "--jobs", "1", "--quiet"]) == EXIT_OK
    assert main(["plot", str(out), "--quiet"]) == EXIT_OK
    for stem in SWEEP_FIGURES:
        assert (out / "figures" / f"{stem}.png").stat().st_size > 0
    figs = sweep_figures(out)
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    for stem, fig in figs.items():
        key = {"sweep_e_f": "e_f", "sweep_iae": "iae"}[stem]
        for ax, dof in zip(fig.get_axes(), ["x", "y", "z", "phi", "theta", "psi"], strict=True):
            assert UNIT.search(ax.get_ylabel())
            assert [t.get_text() for t in ax.get_xticklabels()] == ["pid", "openloop"]
            assert len(ax.patches) == 2, "one box per controller"
            medians = [float(np.median([r["metrics"][dof][key] for r in runs
                                        if r["controller"] == c])) for c in ("pid", "openloop")]
            drawn = [float(line.get_ydata()[0]) for line in ax.get_lines()
                     if line.get_gid() == "median"]
            assert drawn == pytest.approx(medians)


def test_plot_of_a_directory_that_is_no_output_is_bad_input(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "expected summary.json" in capsys.readouterr().err
    (tmp_path / "summary.json").write_text(json.dumps({"runs": [{"controller": "a"}]}))
    assert main(["plot", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "a.npz is missing" in capsys.readouterr().err
    assert main(["plot", str(tmp_path), "--format", "gif"]) == EXIT_BAD_INPUT
    assert not (tmp_path / "figures").exists()
