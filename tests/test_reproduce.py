"""The headless report: the command line runs an experiment and writes its files."""

import json
import subprocess
import sys

import pytest

from pegtutor.reproduce import catalogue, check_names, experiments, reproduce


def test_scene_experiment_writes_report(tmp_path):
    report = reproduce(tmp_path, only=["scene"], log=lambda *_: None)
    text = report.read_text()
    assert "## The scene" in text and "(0.700, 0.225)" in text
    assert (tmp_path / "scene.png").stat().st_size > 10_000
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["scene"]["target"] == pytest.approx([0.7, 0.225])


def test_unknown_experiment_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="unknown experiment"):
        reproduce(tmp_path, only=["nope"])


def test_command_line(tmp_path):
    names = [e.name for e in experiments()]
    out = subprocess.run(
        [sys.executable, "-m", "pegtutor", "reproduce", "--list", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert all(name in out for name in names)
    help_text = subprocess.run(
        [sys.executable, "-m", "pegtutor", "reproduce", "--help"], capture_output=True, text=True
    ).stdout
    assert "--only" in help_text and "--out" in help_text


def test_the_catalogue_read_from_the_source_is_what_the_experiments_register():
    """``catalogue`` (names, titles, orders from the ``@experiment`` lines, nothing imported)
    must be exactly the registry that importing the experiments builds, in report order."""
    listed = catalogue()
    assert listed == [(e.name, e.title, e.order) for e in experiments()]
    assert len(listed) >= 13 and "cartpole-swingup" in [name for name, _, _ in listed]


def test_listing_and_checking_names_import_no_experiment():
    probe = (
        "import sys\n"
        "from pegtutor.reproduce import catalogue, check_names\n"
        "catalogue()\n"
        "check_names(['scene', 'pilco-arm'])\n"
        "print(sorted(m for m in sys.modules if m.startswith('pegtutor.experiments.')"
        " or m in ('matplotlib', 'pymunk', 'scipy')))"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "[]"
    with pytest.raises(ValueError, match=r"unknown experiment\(s\) \['nope'\]; known: \['scene'"):
        check_names(["scene", "nope"])


@pytest.mark.parametrize(
    "args", [["--only", "scene", "arm-sandbox"], ["--only", "scene", "--only", "arm-sandbox"]]
)
def test_only_takes_several_names_either_way(tmp_path, args):
    from pegtutor.__main__ import main

    assert main(["reproduce", "--out", str(tmp_path), *args]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    assert sorted(results) == ["arm-sandbox", "scene"]


def test_tracking_experiment_meets_the_accuracy_the_course_claims(tmp_path):
    report = reproduce(tmp_path, only=["tracking"], log=lambda *_: None)
    results = json.loads((tmp_path / "results.json").read_text())["tracking"]
    for name in ("good", "poor", "occluded", "phone"):
        assert results[name]["mean_px"] <= 1.0, name
    # only the occluded video loses frames: those where a card hides the block
    assert {n: results[n]["lost"] for n in ("good", "poor", "occluded", "phone")} == {
        "good": 0,
        "poor": 0,
        "occluded": 6,
        "phone": 0,
    }
    assert "tracking_fig31.png" in report.read_text()
    assert (tmp_path / "tracking_fig31.png").stat().st_size > 50_000
    # the report's guided paths are the ones notebooks 03 and 04 use (one number, one definition)
    from pegtutor.demo import demo_cells

    for name in ("good", "poor"):
        assert results[name]["cells_20x20"] == len(demo_cells(name, 20)), name
    assert results["poor"]["cells_20x20"] == 34  # the length notebook 03 prints
