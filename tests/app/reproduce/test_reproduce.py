"""The reproduced experiments: splits, grids, resume, and the door end to end."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from reference_values import DOOR_MSE
from stub_models import Constant

from chronoenv.app.cli import main
from chronoenv.app.reproduce import SCENARIOS, reproduce
from chronoenv.app.reproduce import scenario_report as report
from chronoenv.app.reproduce.claims import BEGIN, END, results_table, splice_table, table_in
from chronoenv.app.reproduce.grid import MODEL_NAMES, candidate_grid, resolve_models
from chronoenv.app.reproduce.pedestrian_scenarios import (
    _scores,
    count_grid,
    recording_windows,
    validation_windows,
)
from chronoenv.app.reproduce.presence_scenarios import PresenceSplit, presence_tasks
from chronoenv.app.reproduce.scenario_report import FileSplit, run_protocol
from chronoenv.app.reproduce.scores_csv import read_scores_csv
from chronoenv.app.reproduce.split_scenarios import is_training_period
from chronoenv.data import Detections, Presence
from predictors import ESTIMATORS, Mean

MONDAY = 1704067200.0


def write_split(folder, n_tests=2, weeks=2):
    """A tiny door split in the shared datasets' layout: test_0 is the training set."""
    folder.mkdir(parents=True)
    t = MONDAY + np.arange(0, weeks * 604800, 600.0)
    y = ((t % 86400) // 3600 == 9).astype(int)
    np.savetxt(folder / "training_data.txt", np.column_stack([t, y]), fmt="%d")
    for i in range(n_tests):
        tt = t if i == 0 else t[-1] + 600.0 * (1 + np.arange(144)) + i * 86400
        np.savetxt(folder / f"test_times_{i}.txt", tt, fmt="%d")
        np.savetxt(folder / f"test_data_{i}.txt", ((tt % 86400) // 3600 == 9).astype(int), fmt="%d")


def test_model_names_and_grid():
    assert resolve_models(["fremen", "HYT-em", "week-hist"]) == ["FreMEn", "HyT-EM", "WeekHist"]
    assert resolve_models(["week_hist", "HyT_KM"]) == ["WeekHist", "HyT-KM"]  # as compare
    assert tuple(cls.label for cls in ESTIMATORS) == MODEL_NAMES
    # Every estimator has a grid, and every random one is seeded.
    for _, _, estimator in candidate_grid("binary"):
        assert estimator.get_params().get("random_state", 0) is not None
    with pytest.raises(ValueError, match="unknown model 'lstm'"):
        resolve_models(["lstm"])
    grid = candidate_grid("binary", ["mean", "hist", "fremen"])
    assert [(m, p) for m, p, _ in grid] == [
        ("Mean", None),
        ("Hist", 1),
        ("Hist", 4),
        ("Hist", 12),
        ("Hist", 24),
        ("FreMEn", 1),
        ("FreMEn", 2),
        ("FreMEn", 3),
        ("FreMEn", 4),
        ("FreMEn", 5),
    ]


class CountingMean(Mean):
    fits = 0

    def fit(self, X, y):
        type(self).fits += 1
        return super().fit(X, y)


def test_protocol_resumes_without_refitting(tmp_path):
    t = np.arange(100.0)
    y = (t % 10 == 0).astype(float)
    task = FileSplit((t, y), {"a": (t, y), "b": (t + 1, y)})
    candidates = [("Mean", None, CountingMean())]
    CountingMean.fits = 0
    (first,) = run_protocol("tiny", candidates, [task], tmp_path, progress=False, n_jobs=1)
    assert CountingMean.fits == 1
    (again,) = run_protocol("tiny", candidates, [task], tmp_path, progress=False, n_jobs=1)
    assert CountingMean.fits == 1
    assert again.scores == first.scores  # read back from the file: the rows just written
    with (tmp_path / "mse.csv").open() as f:
        assert len(list(csv.reader(f))) == 3  # header + two files, no duplicates


def test_a_run_killed_between_a_models_rows_resumes_without_duplicates(tmp_path):
    t = np.arange(100.0)
    y = (t % 10 == 0).astype(float)
    task = FileSplit((t, y), {"a": (t, y), "b": (t + 1, y)})
    candidates = [("Mean", None, Mean())]
    (first,) = run_protocol("tiny", candidates, [task], tmp_path, progress=False, n_jobs=1)
    path = tmp_path / "mse.csv"
    header, row_a, _ = path.read_text().splitlines(keepends=True)
    path.write_text(header + row_a + row_a[:7])  # killed while writing the second row
    with pytest.warns(RuntimeWarning, match="was cut") as warned:
        (again,) = run_protocol("tiny", candidates, [task], tmp_path, progress=False, n_jobs=1)
    assert len(warned) == 1
    assert sorted(again.scores, key=str) == sorted(first.scores, key=str)
    with path.open() as f:
        assert sorted(row[2] for row in list(csv.reader(f))[1:]) == ["a", "b"]


def test_protocol_parses_each_scores_file_once(tmp_path, monkeypatch):
    t = np.arange(100.0)
    y = (t % 10 == 0).astype(float)
    task = FileSplit((t, y), {"a": (t, y), "b": (t + 1, y)})
    reads = []

    def counting_read(path):
        reads.append(Path(path).name)
        return read_scores_csv(path)

    monkeypatch.setattr(report, "read_scores_csv", counting_read)
    for _ in range(2):  # the first run finds no file; the second resumes from both
        run_protocol(
            "tiny", [("Mean", None, Mean())], [task], tmp_path, False, 1, protocol="held-out"
        )
    assert sorted(reads) == ["mse.csv", "validation.csv"]


def test_door_command_on_a_user_split(tmp_path):
    write_split(tmp_path / "data" / "greg_door_2016_min", n_tests=3)
    code = main(
        [
            "reproduce",
            "door",
            "--data",
            str(tmp_path / "data"),
            "--out",
            str(tmp_path / "out"),
            "--models",
            "mean,fremen",
            "--no-progress",
        ]
    )
    assert code == 0
    with (tmp_path / "out" / "door" / "mse.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {r["file"] for r in rows} == {f"greg_door_2016_min:test_{i}" for i in range(3)}
    assert len(rows) == 6 * 3  # Mean + FreMEn 1..5 on three files
    summary = (tmp_path / "out" / "door" / "summary.md").read_text()
    assert "FreMEn" in summary and "greg_door_2016_min_errors.png" in summary
    assert (tmp_path / "out" / "door" / "greg_door_2016_min_errors.png").read_bytes()[:4] == (
        b"\x89PNG"
    )


def test_missing_data_is_a_clear_error(tmp_path, capsys):
    assert main(["reproduce", "velocity", "--data", str(tmp_path), "--out", str(tmp_path)]) == 2
    assert "witham_velocity" in capsys.readouterr().err
    with pytest.raises(ValueError, match="unknown scenario"):
        reproduce("doors", tmp_path, tmp_path)


def test_an_out_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    write_split(tmp_path / "data" / "greg_door_2016_min")
    (tmp_path / "out").write_text("mine")
    argv = ["reproduce", "door", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "out")]
    assert main([*argv, "--models", "mean", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("chronoenv reproduce: error: ") and err.count("\n") == 1, err
    assert str(tmp_path / "out") in err
    assert (tmp_path / "out").read_text() == "mine"


@pytest.mark.parametrize(
    ("scenario", "folders"),
    [
        ("door", "greg_door_2016_min, tom_door_2013_min"),
        ("presence", "activity_aruba, activity_witham, brayford_presence"),
    ],
)
def test_a_dataset_folder_given_as_the_data_root_says_what_the_root_holds(
    tmp_path, capsys, scenario, folders
):
    write_split(tmp_path / "greg_door_2016_min")  # the folder `chronoenv fetch` prints
    argv = ["reproduce", scenario, "--data", str(tmp_path / "greg_door_2016_min")]
    assert main([*argv, "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert f"(looked for {folders}): the data root (--data) is the folder that holds" in err


def test_presence_tasks_cut_days_per_place():
    minutes = 6 * 1440
    location = (np.arange(minutes) // 60) % 2  # alternate places every hour
    presence = Presence(
        places=["a", "b"],
        times=MONDAY + 60.0 * np.arange(minutes),
        presence=np.column_stack([location == 0, location == 1]),
        location=location,
        activities=None,
        activity=None,
        step=60.0,
    )
    tasks = presence_tasks(presence, PresenceSplit(None, train_days=4, file_days=1))
    assert len(tasks) == 2
    t_train, y_train = tasks[1].train
    assert t_train.size == 4 * 144 and np.all(np.diff(t_train) == 600.0)
    assert y_train.mean() == 0.5
    assert list(tasks[1].tests) == ["b:day_1", "b:day_2"]
    t_test, y_test = tasks[1].tests["b:day_2"]
    assert t_test[0] == MONDAY + 5 * 86400 and y_test.mean() == 0.5


def test_count_grid_counts_every_detection_in_its_cell():
    times = np.array([10.0, 20.0, 650.0, 700.0, 1300.0])
    positions = np.array([[0.05, 0.05], [0.05, 0.05], [0.15, 0.05], [0.05, 0.15], [0.1, 0.1]])
    d = Detections(times, positions, (0.0, 2000.0), (0.0, 0.2), (0.0, 0.2))
    grid = count_grid(d, (0.0, 1200.0), cell=0.1, step=600.0)
    assert grid.counts.shape == (2, 4)
    np.testing.assert_array_equal(grid.counts, [[2, 0, 0, 0], [0, 1, 1, 0]])
    np.testing.assert_allclose(grid.centres[1], [0.15, 0.05])
    np.testing.assert_allclose(grid.times, [300.0, 900.0])


def test_recording_windows_take_the_common_hours():
    day = 86400.0
    times = np.array([8.4, 17.8, day / 3600 + 9.2, day / 3600 + 18.2]) * 3600
    d = Detections(times, np.zeros((4, 2)), (0.0, 2 * day), (0.0, 1.0), (0.0, 1.0))
    learn, act = recording_windows(d)
    assert learn == (9.5 * 3600, 17.5 * 3600)
    assert act == (day + 9.5 * 3600, day + 17.5 * 3600)


@pytest.mark.slow
def test_reproduce_door_on_the_shared_data(datasets, tmp_path):
    results = reproduce("door", datasets, tmp_path, progress=False, log=lambda _: None)
    greg = results[0]
    for (model, parameter), expected in DOOR_MSE.items():
        got = [s.mse for s in greg.scores if s.model == model and s.parameter == parameter]
        np.testing.assert_allclose(got, expected, atol=1e-4)
    hypertime = min(("HyT-EM", "HyT-KM"), key=greg.total)
    fremen_5 = sum(DOOR_MSE[("FreMEn", 5)])
    assert greg.total(hypertime) < fremen_5
    summary = (tmp_path / "door" / "summary.md").read_text()
    assert "against FreMEn_5" in summary.splitlines()[4]
    assert "significantly better" in summary.splitlines()[4]
    assert "not significantly" not in summary.splitlines()[4]


class Failing(Constant):
    def fit(self, X, y):
        raise RuntimeError("boom\nsecond line")


def test_held_out_protocol_on_a_known_answer(tmp_path):
    # The last 20 % of the training samples are 1, the rest 0; the later test files are 0.
    # The paper's protocol (file 0 = the training set counted) picks C_0.0; the validation
    # block picks C_1.0, which is then scored on f1 and f2 only.
    t = np.arange(100.0)
    y = (t >= 80).astype(float)
    zeros = np.zeros(20)
    tests = {
        "f0": (t, y),
        "f1": (100 + np.arange(20.0), zeros),
        "f2": (120 + np.arange(20.0), zeros),
    }
    task = FileSplit((t, y), tests, reconstruction=frozenset({"f0"}))
    candidates = [("C", 0.0, Constant(0.0)), ("C", 1.0, Constant(1.0))]
    paper, held = run_protocol(
        "tiny", candidates, [task], tmp_path, progress=False, n_jobs=1, protocol="held-out"
    )
    assert paper.best == {"C": 0.0} and paper.total("C") == pytest.approx(0.2)
    assert held.name == "tiny (held-out)" and held.best == {"C": 1.0}
    assert {s.file for s in held.scores} == {"f1", "f2"}
    assert held.total("C") == pytest.approx(2.0)
    with (tmp_path / "validation.csv").open() as f:
        rows = {(r["parameter"], r["file"]): float(r["mse"]) for r in csv.DictReader(f)}
    assert rows == {("0.0", "tiny:0:validation"): 1.0, ("1.0", "tiny:0:validation"): 0.0}
    # A second dataset in the same folder keeps its own validation rows and choice.
    other = FileSplit((t, 1 - y), {"g0": (t, 1 - y), "g1": (100 + np.arange(20.0), zeros + 1)})
    _, held_other = run_protocol(
        "other", candidates, [other], tmp_path, progress=False, n_jobs=1, protocol="held-out"
    )
    assert held_other.best == {"C": 0.0}


def test_a_failing_model_is_reported_and_the_others_go_on(tmp_path):
    t = np.arange(50.0)
    task = FileSplit((t, t % 2), {"a": (t, t % 2), "b": (t, t % 2)})
    candidates = [("C", 0.5, Constant(0.5)), ("Bad", None, Failing())]
    (result,) = run_protocol("tiny", candidates, [task], tmp_path, progress=False, n_jobs=1)
    assert result.best == {"C": 0.5}
    assert result.failures == ["tiny: Bad: RuntimeError: boom"]


def test_reproduce_exits_non_zero_with_one_line_per_failed_model(tmp_path, monkeypatch, capsys):
    write_split(tmp_path / "data" / "greg_door_2016_min")
    monkeypatch.setattr(
        "chronoenv.app.reproduce.split_scenarios.candidate_grid",
        lambda value_type, models: [("Mean", None, Mean()), ("Bad", None, Failing())],
    )
    argv = ["reproduce", "door", "--data", str(tmp_path / "data"), "--out", str(tmp_path)]
    assert main([*argv, "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["chronoenv reproduce: model failed: greg_door_2016_min: Bad: RuntimeError: boom"]


def test_help_lists_every_scenario(capsys):
    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    text = capsys.readouterr().out
    for scenario in (*SCENARIOS, "all", "held-out"):
        assert scenario in text


def test_held_out_door_writes_claims_and_the_readme_table(tmp_path):
    write_split(tmp_path / "data" / "greg_door_2016_min", n_tests=3)
    readme = tmp_path / "README.md"
    readme.write_text(f"# r\n\n{BEGIN}\nold\n{END}\n\nafter\n")
    argv = ["reproduce", "door", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "out")]
    argv += ["--models", "mean,week-hist,fremen", "--protocol", "held-out", "--no-progress"]
    assert main([*argv, "--readme", str(readme)]) == 0
    claims = json.loads((tmp_path / "out" / "claims.json").read_text())
    assert [row["protocol"] for row in claims["door"]] == ["paper", "held-out"]
    held = claims["door"][1]
    assert held["files"] == 2  # test_0, the training set itself, is left out
    assert held["week_hist"]["week_hist"].startswith("WeekHist_")
    table = (tmp_path / "out" / "README_table.md").read_text().strip()
    assert table == results_table(claims)
    assert table_in(readme) == table
    assert readme.read_text().endswith("\n\nafter\n")
    summary = (tmp_path / "out" / "door" / "summary.md").read_text()
    assert "## greg_door_2016_min (held-out)" in summary
    assert "Against the weekly histogram" in summary
    with pytest.raises(ValueError, match="no table markers"):
        splice_table(tmp_path / "out" / "README_table.md", table)


def test_pedestrian_scores_over_every_cell_and_over_cells_with_detections():
    truth = np.array([[0.0, 2.0], [0.0, 1.0]])
    predicted = np.array([[1.0, 1.0], [0.0, 0.0]])
    every, detected = _scores("M", None, "g", predicted, truth)
    assert every.mse == pytest.approx((1 + 1 + 0 + 1) / 4)
    assert detected.mse == pytest.approx((1 + 1) / 2)  # the cells holding 2 and 1 people
    assert detected.binary_error == pytest.approx(0.5)  # 1.0 > 0.5 is occupied, 0.0 is not


def test_pedestrian_validation_window_is_the_last_fifth_on_whole_half_hours():
    learn = (9.5 * 3600, 17.5 * 3600)  # 8 h: 6.5 h (13 half hours) to fit, 1.5 h to validate
    assert validation_windows(learn) == ((9.5 * 3600, 16.0 * 3600), (16.0 * 3600, 17.5 * 3600))
    with pytest.raises(ValueError, match="too short"):
        validation_windows((0.0, 1800.0))


def test_the_training_period_is_recognised_up_to_one_sampling_step():
    t = np.arange(0.0, 6000.0, 60.0)
    assert is_training_period(t, t)
    assert is_training_period(t - 59.0, t)  # tom_door_2013_min's test_0
    assert not is_training_period(t + 60.0, t)
    assert not is_training_period(t[:-1], t)


def test_readme_table_is_the_one_reproduce_all_generated():
    # reproduce_all_claims.json beside this file is OUT/claims.json of the run the README reports.
    claims = json.loads((Path(__file__).parent / "reproduce_all_claims.json").read_text())
    assert table_in(Path(__file__).parents[3] / "README.md") == results_table(claims)
