"""JSON summary and tables in the layout of the paper's Tables 2 and 3."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from auv_mj.outputs.report import (
    PAPER_TABLE_2,
    PAPER_TABLE_3,
    csv_table,
    format_value,
    markdown_report,
    markdown_table,
    paper_comparison_table,
    summary_dict,
    write_summary,
    write_table,
)
from auv_mj.run.metrics import dof_metrics
from auv_mj.run.results import DOF_NAMES

PAPER_HEADERS = ("Overshoot", "Peak time", "Settling time (0.05 criteria)", "RMS", "e_f")
ROWS = ("x_e", "y_e", "z_e", "φ_e", "θ_e", "ψ_e")


def _entry(label: str, name: str, amp: float) -> dict:
    t = np.linspace(0.0, 10.0, 1001)
    e = amp * np.exp(-t)[:, None] * np.ones(6)
    e[:, 5] = 1.0  # psi never settles
    metrics = dof_metrics(t, e, np.full((t.size, 6), -2.0), np.full((t.size, 6), 2.0))
    return {
        "controller": label, "controller_name": name, "status": "ok", "reason": "",
        "steps": t.size, "wall_time_s": 0.1, "time_final": 10.0, "metrics": metrics,
        "saturation_fraction": {"any": 0.25}, "max_abs_command": {"overall": 12.0},
        "control_energy": 3.0,
    }


@pytest.fixture
def summary() -> dict:
    return summary_dict("paper_s1", 7, [_entry("ppc", "ppc_nn", 3.0),
                                        _entry("nppofc", "nppofc", 1.0)])


def test_summary_round_trips_through_json_without_nan(summary, tmp_path):
    summary["runs"][0]["metrics"]["x"]["rms"] = float("nan")  # must become null
    path = write_summary(tmp_path / "out" / "summary.json", summary)
    loaded = json.loads(path.read_text())
    assert loaded["scenario"] == "paper_s1" and loaded["seed"] == 7
    assert loaded["runs"][0]["metrics"]["x"]["rms"] is None
    assert loaded["runs"][1]["metrics"]["psi"]["settling_time"] is None
    assert "NaN" not in path.read_text()
    assert list(path.parent.iterdir()) == [path]  # no temp file left behind
    # the positional form gives the same file
    p2 = write_summary(tmp_path / "b.json", "paper_s1", 7, summary["runs"])
    assert json.loads(p2.read_text())["runs"][1] == loaded["runs"][1]


def test_markdown_table_has_six_rows_and_the_papers_headers(summary):
    table = markdown_table(summary["runs"][0])
    lines = table.strip().splitlines()
    assert len(lines) == 2 + 6
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header[0] == "Tracking error"
    assert tuple(header[1:6]) == PAPER_HEADERS
    assert [ln.split("|")[1].strip() for ln in lines[2:]] == list(ROWS)
    psi = [c.strip() for c in lines[-1].strip("|").split("|")]
    assert psi[3] == "inf"  # never settled


def test_numbers_are_formatted_to_four_significant_digits():
    assert format_value(3.14159265) == "3.142"
    assert format_value(2.845e-4) == "0.0002845"
    assert format_value(None, "settling_time") == "inf"
    assert format_value(None) == "—"
    assert format_value(True) == "yes"


def test_markdown_report_has_one_table_per_run_and_an_e_f_comparison(summary):
    text = markdown_report(summary)
    assert text.count("| Tracking error | Overshoot |") == 2
    assert "e_f" in text and "| Tracking error | ppc | nppofc |" in text


def test_csv_has_one_row_per_run_and_dof(summary):
    rows = list(csv.DictReader(io.StringIO(csv_table(summary))))
    assert len(rows) == 2 * 6
    assert [r["dof"] for r in rows[:6]] == list(DOF_NAMES)
    assert rows[5]["settling_time"] == "inf"
    assert float(rows[0]["overshoot"]) == pytest.approx(3.0)


def test_write_table_picks_the_format_from_the_suffix(summary, tmp_path):
    md = write_table(tmp_path / "t.md", summary).read_text()
    assert md.startswith("# Scenario")
    assert write_table(tmp_path / "t.csv", summary).read_text().startswith("scenario,")


def test_paper_tables_are_copied_from_the_paper():
    assert set(PAPER_TABLE_2) == set(PAPER_TABLE_3) == set(DOF_NAMES)
    assert PAPER_TABLE_2["x"]["rms"] == 22.91 and PAPER_TABLE_2["phi"]["e_f"] == 2.845e-4
    assert PAPER_TABLE_3["psi"]["e_f"] == 0.0847
    assert all(PAPER_TABLE_3[d]["settling_time"] is None for d in DOF_NAMES)


def test_paper_comparison_picks_the_table_of_the_controller(summary):
    text = paper_comparison_table(summary["runs"][0])
    assert "22.91" in text and "0.0002845" in text  # Table 2 beside ppc_nn
    text3 = paper_comparison_table(summary["runs"][1])
    assert "17.09" in text3
    assert len(text3.strip().splitlines()) == 8
    with pytest.raises(ValueError):
        paper_comparison_table({"controller": "pid", "controller_name": "pid", "metrics": {}})
