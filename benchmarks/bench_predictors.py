"""Spectrum against plain numpy, and fit/predict times of every model on the door data."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks._timing import best_time
from chronoenv.data import data_root
from chronoenv.utils.markdown import markdown_table
from predictors import FreMEn, Hist, HyperTimeEM, HyperTimeKM, Mean
from predictors.spectrum import fremen_periods, frequency_grid_periods, spectrum


def plain_numpy_spectrum(t: np.ndarray, s: np.ndarray, periods: np.ndarray) -> np.ndarray:
    """The formula by broadcasting, chunked over samples to bound memory (the baseline)."""
    residual = s - s.mean()
    omega = 2 * np.pi / periods
    out = np.zeros(periods.shape[0], dtype=np.complex128)
    for start in range(0, t.shape[0], 20_000):
        phase = np.outer(omega, t[start : start + 20_000])
        out += (np.cos(phase) - 1j * np.sin(phase)) @ residual[start : start + 20_000]
    return out / t.shape[0]


def spectrum_table() -> str:
    rng = np.random.default_rng(0)
    rows = []
    for n in (10_000, 100_000, 1_000_000):
        t = np.sort(rng.uniform(1.45e9, 1.45e9 + 70 * 86400, n))
        s = (rng.random(n) < 0.3).astype(float)
        for k in (100, 1000):
            periods = frequency_grid_periods(604800, k)
            fast = best_time(lambda: spectrum(t, s, periods))  # noqa: B023
            plain = best_time(lambda: plain_numpy_spectrum(t, s, periods), repeat=1)  # noqa: B023
            error = np.abs(
                spectrum(t, s, periods).coefficients - plain_numpy_spectrum(t, s, periods)
            )
            rows.append(
                [
                    f"{n:.0e}",
                    k,
                    f"{plain * 1e3:.1f}",
                    f"{fast * 1e3:.2f}",
                    f"{plain / fast:.0f}x",
                    f"{error.max():.1e}",
                ]
            )
    return markdown_table(
        ["samples l", "periods K", "plain numpy (ms)", "chronoenv (ms)", "speed-up", "max |diff|"],
        rows,
    )


def door_models_table(data: Path) -> str:
    train = np.loadtxt(data / "greg_door_2016_min" / "training_data.txt")
    t, y = train[:, 0], train[:, 1]
    models = [("Mean", Mean()), ("Hist_24", Hist(24)), ("FreMEn_5", FreMEn(5))]
    models += [(f"HyT-EM_{k}", HyperTimeEM(n_components=k)) for k in (1, 3, 5)]
    models.append(("HyT-KM", HyperTimeKM()))
    rows = []
    for name, model in models:
        fit = best_time(lambda: model.fit(t, y), repeat=1 if "HyT" in name else 3)  # noqa: B023
        predict = best_time(lambda: model.predict(t))  # noqa: B023
        rows.append([name, f"{fit:.3f}", f"{predict * 1e3:.1f}", f"{t.size / fit:,.0f}"])
    table = markdown_table(
        ["model", "fit (s), incl. period search", "predict 96,480 (ms)", "samples/s fitted"], rows
    )
    return f"Door training set, {t.size:,} samples.\n\n{table}"


def hyt_em_against_sklearn_table(data: Path) -> str:
    """HyT-EM_5's whole period search on the door against ONE scikit-learn GaussianMixture(5)
    fit on as many samples of the final model's dimension (value + cos/sin per period), in
    the same run, with scikit-learn's default BLAS threads and on one thread as HyT-EM runs,
    and HyT-KM's fit with the authors' settings."""
    from sklearn.mixture import GaussianMixture
    from threadpoolctl import threadpool_limits

    from predictors.hypertime import hypertime_features

    train = np.loadtxt(data / "greg_door_2016_min" / "training_data.txt")
    t, y = train[:, 0], train[:, 1]
    model = HyperTimeEM(n_components=5)
    search = best_time(lambda: model.fit(t, y), repeat=3)
    # 9-D as in the paper's door model: the value and the 4 strongest FreMEn periods.
    door_spectrum = spectrum(t, y, fremen_periods())
    strongest = door_spectrum.periods[door_spectrum.strongest(4)]
    features = np.column_stack([y, hypertime_features(t, strongest)])
    mixture = GaussianMixture(5, random_state=0)
    one_fit = best_time(lambda: mixture.fit(features), repeat=3)
    # HyT-EM runs its products on one BLAS thread: scikit-learn so too, for a fair ratio.
    with threadpool_limits(limits=1, user_api="blas"):
        one_thread_fit = best_time(lambda: mixture.fit(features), repeat=3)
    km = HyperTimeKM()
    km_fit = best_time(lambda: km.fit(t, y), repeat=1)
    sklearn_fit = f"one sklearn GaussianMixture(5) on {features.shape[0]:,} x {features.shape[1]}-D"
    rows = [
        [f"HyT-EM_5 period search ({len(model.periods_)} periods)", f"{search:.2f}", ""],
        [sklearn_fit, f"{one_fit:.2f}", f"{search / one_fit:.2f}"],
        [
            f"{sklearn_fit}, one BLAS thread",
            f"{one_thread_fit:.2f}",
            f"{search / one_thread_fit:.2f}",
        ],
        [f"HyT-KM (authors' search: {km.n_clusters_} clusters)", f"{km_fit:.2f}", ""],
    ]
    return markdown_table(["fit", "seconds (best of runs)", "HyT-EM_5 / sklearn"], rows)


def predict_distribution_table(data: Path) -> str:
    """predict_distribution of the continuous models fitted on the Witham edge velocity:
    p(speed | t) on a grid of 101 speeds at 10,000 times."""
    from chronoenv.data.series import load_split

    train = load_split(data / "witham_velocity").train
    times = np.linspace(train.times.min(), train.times.max(), 10_000)
    grid = np.linspace(0.0, 1.2 * train.values.max(), 101)
    models = [(f"HyT-EM_{k}", HyperTimeEM(n_components=k)) for k in (1, 3, 5)]
    models.append(("HyT-KM", HyperTimeKM()))
    rows = []
    for name, model in models:
        model.fit(train.times, train.values)
        seconds = best_time(lambda: model.predict_distribution(times, grid))  # noqa: B023
        rows.append([name, f"{seconds * 1e3:.1f}"])
    table = markdown_table(["model", "predict_distribution (ms)"], rows)
    return f"{times.size:,} times x {grid.size} speeds.\n\n{table}"


def forecast_table(data: Path) -> str:
    """Forecast tables of the Witham map (62 edges) over a week of 1-minute bins."""
    from chronoenv.core.forecast import build_forecast
    from chronoenv.core.timegrid import TimeGrid
    from chronoenv.data.recorded_worlds import witham_world

    world = witham_world(data)
    grid = TimeGrid(world.act_span[0], 60.0, 7 * 1440)
    rows = []
    for name, model in [
        ("static (no model)", None),
        ("FreMEn_2", FreMEn(2)),
        ("FreMEn_5", FreMEn(5)),
        ("Hist_24", Hist(24)),
    ]:
        seconds = best_time(lambda: build_forecast(world, model, grid))  # noqa: B023
        rows.append([name, f"{seconds:.3f}"])
    table = markdown_table(["model", "build (s)"], rows)
    what = f"{len(world.edges)} edges x {grid.count:,} one-minute bins (success and duration)"
    return f"{what}.\n\n{table}"


def run() -> str:
    sections = ["## Spectrum (FreMEn periodogram)\n\n" + spectrum_table()]
    data = data_root()
    if (data / "greg_door_2016_min").is_dir():
        sections.append("## Models on the door data\n\n" + door_models_table(data))
        sections.append(
            "## HyT-EM's search against one scikit-learn mixture\n\n"
            + hyt_em_against_sklearn_table(data)
        )
        sections.append("## Forecast of the Witham map\n\n" + forecast_table(data))
    else:
        sections.append(f"## Models on the door data\n\nskipped: no data at {data}")
    velocity = "## Distributions of the Witham edge velocity\n\n"
    if (data / "witham_velocity").is_dir():
        sections.append(velocity + predict_distribution_table(data))
    else:
        sections.append(f"{velocity}skipped: no data at {data}")
    return "\n\n".join(sections)
