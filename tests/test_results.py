"""What a result tells its user: exit status, completeness and warnings, legend, witnesses in
the mechanism's variables, and the CLI's conventions around it."""

import json
import math
import subprocess
import sys
import time

import pytest
from service_support import ROOT, free_port, mechanism

import solver
from singmap.cli import main
from solver.legend import TYPE_MEANINGS
from solver.report import exit_status, paragraph, warnings_of

FOURBAR = ROOT / "examples" / "fourbar.json"


@pytest.fixture(scope="module")
def fourbar_result(tmp_path_factory):
    """The four-bar classified at sigma 0.1 (its four dead-point boxes), and the exit status."""
    out = tmp_path_factory.mktemp("fourbar") / "result.json"
    status = main(["classify", str(FOURBAR), "--sigma", "0.1", "--processes", "1", "-o", str(out)])
    return json.loads(out.read_text()), status


def classify(tmp_path, mech: dict, *options: str) -> tuple[int, dict]:
    """Classify a mechanism given as a dict; the exit status and the document."""
    path, out = tmp_path / "mech.json", tmp_path / "result.json"
    path.write_text(json.dumps(mech))
    status = main(["classify", str(path), "--processes", "1", "-o", str(out), *options])
    return status, json.loads(out.read_text())


def codes(document: dict) -> list[str]:
    """The codes of a document's warnings."""
    return [w["code"] for w in document["warnings"]]


def test_a_complete_result_exits_0_with_no_warning(fourbar_result):
    document, status = fourbar_result
    assert status == 0 and document["complete"] is True and document["warnings"] == []
    assert document["exit_status"] == 0


def test_a_truncated_run_exits_3_with_a_warning(tmp_path, capsys):
    status, document = classify(tmp_path, mechanism("fourbar"), "--max-boxes", "5")
    assert status == 3 and document["complete"] is False and codes(document) == ["truncated"]
    err = capsys.readouterr().err
    assert "INCOMPLETE" in err and "warning: a limit" in err


def test_max_seconds_bounds_the_whole_command(tmp_path, capsys):
    started = time.monotonic()
    status, document = classify(tmp_path, mechanism("planar_2dof"), "--max-seconds", "1")
    assert status == 3 and codes(document) == ["truncated"]
    assert time.monotonic() - started < 6  # each phase used to get the whole limit
    assert document["options"]["max_seconds"] == 1


def test_a_mechanism_that_cannot_be_assembled_exits_4(tmp_path, capsys):
    long_coupler = mechanism("fourbar")
    long_coupler["equations"] = ["2*cos(t1) + 10*cos(t2) = 4 + 3*cos(t3)",
                                 "2*sin(t1) + 10*sin(t2) = 3*sin(t3)"]
    status, document = classify(tmp_path, long_coupler, "--sigma", "0.2")
    assert status == 4 and document["complete"] and codes(document) == ["no_configuration"]
    assert "cannot be assembled" in capsys.readouterr().err


def test_ranges_that_exclude_every_solution_exit_4(tmp_path, capsys):
    far = mechanism("arm2r")
    far["variables"][0]["range"] = [3, 4]  # the tip reaches 1.8 at most
    status, document = classify(tmp_path, far, "--sigma", "0.2")
    assert status == 4 and codes(document) == ["no_configuration"] and document["boxes"] == []


def test_no_singularity_in_ranges_that_assemble_is_a_complete_empty_result(tmp_path, capsys):
    bent = mechanism("arm2r")
    bent["variables"][3]["range"] = [0.5, 2.5]  # the elbow never stretches nor folds
    status, document = classify(tmp_path, bent, "--sigma", "0.2")
    assert status == 0 and document["complete"] and document["warnings"] == []
    assert "no singularities in the given ranges" in capsys.readouterr().err


def test_the_result_records_its_input_version_and_options(fourbar_result):
    document, _ = fourbar_result
    assert document["format_version"] == 2 and document["singmap_version"] == solver.__version__
    assert document["mechanism"]["name"] == "fourbar"
    assert document["mechanism"]["equations"] == mechanism("fourbar")["equations"]
    assert document["options"] == {"sigma": 0.1, "classify": True, "max_boxes": None,
                                   "max_seconds": None, "refine_floor": None}


def test_the_legend_spells_out_the_classes_that_occur_and_the_tests(fourbar_result):
    legend = fourbar_result[0]["legend"]
    assert [entry["label"] for entry in legend["classes"]] == ["(RI, IO)"]
    assert legend["classes"][0]["types"] == [
        "RI: redundant input — an input speed that moves no output",
        "IO: impossible output — an output speed the mechanism cannot reach"]
    assert legend["types"] == TYPE_MEANINGS
    assert {f"T{k}" for k in range(1, 9)} <= legend["tests"].keys()
    assert set(legend["outcomes"]) == {"E", "NE"}


def test_witnesses_are_given_in_the_mechanisms_variables(fourbar_result):
    for box in fourbar_result[0]["boxes"]:
        [witness] = box["witnesses"]
        values, q = witness["values"], witness["q"]
        assert list(values) == ["t1", "t2", "t3"]
        for name, angle in values.items():
            assert math.isclose(math.cos(angle), q[f"cos({name})"], abs_tol=1e-12)
            assert math.isclose(math.sin(angle), q[f"sin({name})"], abs_tol=1e-12)
            lo, hi = box["intervals"][name]
            assert lo - 1e-9 <= angle <= hi + 1e-9 or lo - 1e-9 <= angle + 2 * math.pi <= hi + 1e-9
        t1, t2, t3 = values["t1"], values["t2"], values["t3"]
        assert abs(2 * math.cos(t1) + 4 * math.cos(t2) - 4 - 3 * math.cos(t3)) < 1e-9
        assert abs(2 * math.sin(t1) + 4 * math.sin(t2) - 3 * math.sin(t3)) < 1e-9


def test_dash_writes_the_result_to_stdout(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["classify", str(FOURBAR), "--sigma", "0.2", "--processes", "1", "-o", "-"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["mechanism"]["name"] == "fourbar"
    assert not (tmp_path / "-").exists() and "singmap: fourbar:" in captured.err


def error_line(capsys, argv: list[str]) -> str:
    """The one stderr line of a user error (exit status 2)."""
    assert main(argv) == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    return line


def test_an_unwritable_output_is_refused_before_any_work(capsys, tmp_path):
    started = time.monotonic()
    argv = ["classify", str(ROOT / "examples" / "planar_2dof.json"), "-o",
            str(tmp_path / "missing" / "result.json")]
    assert error_line(capsys, argv).startswith("singmap: error: --output: no such directory")
    assert time.monotonic() - started < 1


def test_plot_and_view_of_an_empty_result_are_user_errors(capsys, tmp_path):
    far = mechanism("arm2r")
    far["variables"][0]["range"] = [3, 4]
    classify(tmp_path, far, "--sigma", "0.5")
    capsys.readouterr()
    result = str(tmp_path / "result.json")
    for command, out in (("plot", "fig.png"), ("view", "page.html")):
        line = error_line(capsys, [command, result, "-o", str(tmp_path / out)])
        assert line.startswith(f"singmap: error: {result}: no boxes")


def test_an_unknown_image_format_is_a_user_error(capsys, tmp_path):
    line = error_line(capsys, ["plot", "result.json", "-o", str(tmp_path / "fig.xyz")])
    assert line.startswith("singmap: error: --output: unknown image format 'xyz'")


def test_a_result_of_the_old_format_is_named_as_such(capsys, tmp_path):
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"mechanism": "fourbar", "sigma": 0.1, "boxes": []}))
    line = error_line(capsys, ["plot", str(old), "-o", str(tmp_path / "fig.png")])
    assert "result format 1" in line


def test_worker_without_redis_is_one_error_line(tmp_path):
    env = {"REDIS_URL": f"redis://127.0.0.1:{free_port()}/0", "PATH": "/usr/bin:/bin",
           "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-m", "singmap", "worker", "--processes", "1"],
                         capture_output=True, text=True, env=env, timeout=60)
    assert run.returncode == 2
    [line] = run.stderr.strip().splitlines()
    assert line.startswith("singmap: error: REDIS_URL: cannot reach Redis")


def test_version_and_defaults_in_help(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"singmap {solver.__version__}"
    with pytest.raises(SystemExit):
        main(["classify", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: 0.1)" in text and "(default: result.json)" in text
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "4 no configuration" in " ".join(capsys.readouterr().out.split())


def test_boxes_left_with_no_class_are_reported_as_free_of_singularities_not_warned():
    summary = {"boxes": 7, "by_source": {"forward": 7},
               "candidate_sets": [{"candidates": [["RI", "IO"]], "boxes": 5},
                                  {"candidates": [], "boxes": 2}], "confirmed": []}
    warnings = warnings_of(summary, True, None)
    assert warnings == [] and exit_status(True, warnings) == 0
    text = paragraph("m", summary, True, warnings, 1.0)
    assert "no singularity: 2 boxes of the cover hold no singular configuration" in text
    assert "warning" not in text
    one_class = {**summary, "candidate_sets": summary["candidate_sets"][:1]}
    assert "no singularity" not in paragraph("m", one_class, True, [], 1.0)
