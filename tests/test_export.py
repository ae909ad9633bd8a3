"""``singmap export``: CSV and npz tables that give back result.json's boxes."""

import csv
import io
import json

import numpy as np
import pytest
from service_support import ROOT

from singmap.cli import main
from solver.export import variable_names


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """The classified four-bar at sigma 0.2 (boxes around its two dead points)."""
    out = tmp_path_factory.mktemp("fourbar") / "result.json"
    argv = ["classify", str(ROOT / "examples" / "fourbar.json"), "--sigma", "0.2",
            "--processes", "1", "-o", str(out)]
    assert main(argv) == 0
    return out


def expected_rows(document: dict) -> list[dict]:
    """Per box: source, bounds per variable, classes and tests, as the tables should hold them."""
    rows = []
    for box in document["boxes"]:
        ranges = {**box["intervals"], **box["cs"]}
        rows.append({
            "source": box["source"],
            "bounds": [ranges[name] for name in variable_names(document["mechanism"])],
            "candidates": ";".join(",".join(c) for c in box["candidates"]),
            "confirmed": ";".join(",".join(c) for c in box["confirmed"]),
            "tests": ";".join(f"{t}={o}" for t, o in box["tests"].items()),
        })
    return rows


def test_csv_round_trip(result, tmp_path):
    out = tmp_path / "boxes.csv"
    assert main(["export", str(result), "--format", "csv", "-o", str(out)]) == 0
    document = json.loads(result.read_text())
    table = list(csv.DictReader(io.StringIO(out.read_text())))
    names = variable_names(document["mechanism"])
    assert names == ["t1", "t2", "t3", *(f"{f}(t{k})" for k in (1, 2, 3) for f in ("cos", "sin"))]
    got = [{"source": r["source"],
            "bounds": [[float(r[f"{n}_lo"]), float(r[f"{n}_hi"])] for n in names],
            "candidates": r["candidates"], "confirmed": r["confirmed"], "tests": r["tests"]}
           for r in table]
    assert got == expected_rows(document) and len(got) == len(document["boxes"]) > 0


def test_npz_round_trip(result, tmp_path):
    out = tmp_path / "boxes.npz"
    assert main(["export", str(result), "--format", "npz", "-o", str(out)]) == 0
    document = json.loads(result.read_text())
    table = np.load(out)
    expected = expected_rows(document)
    assert table["variables"].tolist() == variable_names(document["mechanism"])
    bounds = np.array([row["bounds"] for row in expected])
    assert np.array_equal(table["lo"], bounds[:, :, 0])
    assert np.array_equal(table["hi"], bounds[:, :, 1])
    for key in ("source", "candidates", "confirmed", "tests"):
        assert table[key].tolist() == [row[key] for row in expected]


def test_export_defaults_to_the_results_name(result, capsys):
    assert main(["export", str(result)]) == 0
    assert result.with_suffix(".csv").read_text().startswith("source,t1_lo,t1_hi,")
