"""The singmap command line: outputs, plots, and user errors as ``singmap: error: ...``."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from singmap.cli import main

EXAMPLES = Path(__file__).parent.parent / "examples"
VIVIANI = EXAMPLES / "viviani.json"


def error_of(capsys, argv: list[str]) -> str:
    """Run the CLI expecting a user error; its one stderr line."""
    with pytest.raises(SystemExit) as stop:
        status = main(argv)
        raise SystemExit(status)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    return err[0]


@pytest.fixture
def bad_mechanism(tmp_path):
    """A mechanism whose second equation takes the cosine of a real variable."""
    path = tmp_path / "bad.json"
    mechanism = json.loads(VIVIANI.read_text())
    mechanism["equations"][1] = "cos(x) - y"
    path.write_text(json.dumps(mechanism))
    return path


def test_solve_writes_boxes_and_stats(tmp_path):
    out = tmp_path / "boxes.json"
    assert main(["solve", str(VIVIANI), "--sigma", "0.1", "-o", str(out), "--processes", "1"]) == 0
    document = json.loads(out.read_text())
    assert document["mechanism"]["name"] == "viviani" and document["sigma"] == 0.1
    assert document["boxes"] and {"source", "intervals", "cs", "xi"} <= set(document["boxes"][0])
    assert {"seconds", "boxes_processed", "lps"} <= set(document["stats"])
    assert document["summary"]["by_source"] == {"config": len(document["boxes"])}


def test_solve_angles_are_radian_intervals_and_cos_sin(tmp_path):
    out = tmp_path / "boxes.json"
    argv = ["solve", str(EXAMPLES / "fourbar.json"), "--sigma", "0.2", "-o", str(out)]
    assert main([*argv, "--processes", "2", "--max-boxes", "400"]) == 0
    document = json.loads(out.read_text())
    box = document["boxes"][0]
    lo, hi = box["intervals"]["t1"]
    assert -3.15 <= lo < 3.15 and lo <= hi and hi - lo < 2 * 3.15
    assert set(box["cs"]) == {f"{f}({t})" for f in ("cos", "sin") for t in ("t1", "t2", "t3")}


def test_classify_finds_the_four_bars_dead_points(tmp_path):
    """The crank-rocker's only singularities: crank and coupler aligned, class (RI, IO)."""
    out = tmp_path / "result.json"
    argv = ["classify", str(EXAMPLES / "fourbar.json"), "--sigma", "0.1", "-o", str(out)]
    assert main([*argv, "--processes", "2"]) == 0
    document = json.loads(out.read_text())
    assert document["summary"]["by_source"] == {"inverse": len(document["boxes"])}
    assert document["summary"]["candidate_sets"] == [
        {"candidates": [["RI", "IO"]], "boxes": len(document["boxes"])}
    ]
    for box in document["boxes"]:
        assert box["tests"]["T7"] == "NE" and box["tests"]["T8"] == "E"
        assert box["confirmed"] == [["RI", "IO"]]
        assert box["witnesses"][0]["class"] == ["RI", "IO"]
    stats = document["stats"]
    assert stats["classify"]["tests_run"] >= len(document["boxes"])
    assert 0 <= stats["classify"]["decided_by_certificates"] <= stats["classify"]["tests_run"]


def test_limits_stop_a_run_and_say_so(tmp_path):
    out = tmp_path / "boxes.json"
    argv = ["solve", str(EXAMPLES / "planar_2dof.json"), "--sigma", "0.05", "-o", str(out)]
    assert main([*argv, "--max-boxes", "50", "--processes", "1"]) == 3
    stats = json.loads(out.read_text())["stats"]
    assert not stats["complete"] and stats["open_boxes"] > 0
    assert stats["boxes_processed"] <= 50


def test_plot_draws_two_and_three_axes(tmp_path):
    out = tmp_path / "boxes.json"
    main(["solve", str(VIVIANI), "--sigma", "0.1", "-o", str(out), "--processes", "1"])
    for axes in ("x,y", "x,y,z"):
        figure = tmp_path / f"{axes}.png"
        assert main(["plot", str(out), "--axes", axes, "-o", str(figure)]) == 0
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["solve", "nowhere.json"], "singmap: error: file: cannot read nowhere.json"),
        (["solve", str(VIVIANI), "--sigma", "0"], "singmap: error: --sigma: must be positive"),
        (["solve", str(VIVIANI), "--sigma", "abc"], "singmap: error: --sigma: not a number"),
        (["solve", str(VIVIANI), "--processes", "-2"], "singmap: error: --processes: must be"),
        (["solve", str(VIVIANI), "--system", "both"], "singmap: error: --system: invalid choice"),
        (["classify", str(VIVIANI), "--refine-floor", "-1"], "singmap: error: --refine-floor:"),
        (["plot", str(VIVIANI), "--axes", "x"], "singmap: error: --axes: give two or three"),
        (["plot", str(VIVIANI), "--axes", "x,q"], "singmap: error: --axes: unknown variable 'q'"),
        (["plot", "nowhere.json"], "singmap: error: nowhere.json: No such file"),
        (["serve", "--workers", "0"], "singmap: error: --workers: must be positive"),
        (["frobnicate"], "singmap: error: command: invalid choice"),
    ],
)
def test_user_errors_name_the_field(capsys, tmp_path, argv, expected):
    if argv[0] == "plot" and argv[1] == str(VIVIANI):
        boxes = tmp_path / "boxes.json"
        main(["solve", str(VIVIANI), "--sigma", "0.2", "-o", str(boxes), "--processes", "1"])
        capsys.readouterr()
        argv = ["plot", str(boxes), *argv[2:]]
    assert error_of(capsys, argv).startswith(expected)


def test_a_bad_equation_names_the_equation(capsys, bad_mechanism):
    message = error_of(capsys, ["solve", str(bad_mechanism)])
    assert message.startswith("singmap: error: equations[1]: ")


def test_submit_checks_the_mechanism_before_posting(capsys, bad_mechanism):
    message = error_of(capsys, ["submit", str(bad_mechanism), "--url", "http://127.0.0.1:9"])
    assert message.startswith("singmap: error: equations[1]: ")


def test_submit_to_no_service_is_a_user_error(capsys):
    message = error_of(capsys, ["submit", str(VIVIANI), "--url", "http://127.0.0.1:9"])
    assert message.startswith("singmap: error: http://127.0.0.1:9")


def test_singularity_systems_need_roles(capsys):
    message = error_of(capsys, ["solve", str(VIVIANI), "--system", "forward"])
    assert message.startswith("singmap: error: ")


def test_plot_rejects_a_file_that_is_not_a_result(capsys, tmp_path):
    path = tmp_path / "mechanism.json"
    path.write_text(VIVIANI.read_text())
    assert "not a singmap result" in error_of(capsys, ["plot", str(path)])


def test_the_cli_loads_without_the_service():
    code = (
        "import sys, singmap.cli; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'service', 'fastapi', 'rq'}))"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "[]"


def test_the_console_script_lists_every_command():
    run = subprocess.run(["singmap", "--help"], capture_output=True, text=True)
    assert run.returncode == 0
    for command in ("solve", "classify", "plot", "serve", "worker", "submit"):
        assert command in run.stdout
