"""Bearing logs: strict reading, writing, recording from the env, replay (issue 5)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from multiseek.tracklog import (
    LogRecorder,
    log_from_episode,
    parse_log,
    plot_track,
    read_log,
    replay,
    write_estimates,
    write_log,
)

GOOD = """time,seeker,seeker_n,seeker_e,heading_deg,bearing_deg
1,0,60,100,0,0.5
1,1,100,60,90,359.5
2,0,60,100,0,1.0
2,1,100,60,90,0.2
"""


def test_a_good_log_reads_with_steps_grouped_by_time() -> None:
    log = parse_log(GOOD)
    assert len(log) == 4 and log.n_steps == 2
    assert log.seeker.tolist() == [0, 1, 0, 1]
    assert log.pose[1, 2] == pytest.approx(np.pi / 2)
    assert log.bearing[1] == pytest.approx(np.radians(359.5))
    assert log.target is None


def test_the_seeker_column_is_optional() -> None:
    text = "time,seeker_n,seeker_e,heading_deg,bearing_deg\n1,60,100,0,10\n1,100,60,90,20\n"
    log = parse_log(text)
    assert log.seeker.tolist() == [0, 1] and log.n_steps == 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("time,seeker,seeker_n,seeker_e,bearing_deg\n1,0,1,1,3\n", "missing column 'heading_deg'"),
        (
            GOOD.replace("1,1,100,60,90,359.5", "1,1,100,abc,90,359.5"),
            r"row 2 \(line 3\): seeker_e 'abc' is not a number",
        ),
        (
            GOOD.replace("2,0,60,100,0,1.0", "0.5,0,60,100,0,1.0"),
            r"row 3 \(line 4\): time 0.5 goes backwards",
        ),
        (GOOD.replace("359.5", "360"), r"row 2 \(line 3\): bearing_deg 360 outside \[0, 360\)"),
        (GOOD.replace("0.2\n", "-0.2\n"), r"row 4 \(line 5\): bearing_deg -0.2 outside"),
        (
            GOOD.replace("1,1,100,60,90,359.5", "1,0,100,60,90,359.5"),
            "row 2 .*seeker 0 appears twice",
        ),
        (
            GOOD.replace("1,1,100,60,90,359.5", "1,1,100,60,90"),
            r"row 2 \(line 3\): expected 6 fields, got 5",
        ),
        (
            GOOD.replace("2,0,60,100,0,1.0", "2,0,nan,100,0,1.0"),
            "row 3 .*seeker_n 'nan' is not a finite",
        ),
        (GOOD.replace("1,0,60", "1,x,60"), "row 1 .*seeker 'x' is not an integer"),
        ("time,seeker_n,seeker_e,heading_deg,bearing_deg\n", "no measurements"),
        ("", "no header"),
        (GOOD.replace("bearing_deg\n", "bearing_deg,target_n\n"), "missing column 'target_e'"),
    ],
)
def test_a_malformed_log_names_the_row_and_the_reason(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_log(text)


def test_a_malformed_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(GOOD.replace("359.5", "400"))
    with pytest.raises(ValueError, match=r"bad.csv: row 2 \(line 3\): bearing_deg 400"):
        read_log(path)


def test_seekers_outside_the_area_are_refused() -> None:
    log = parse_log(GOOD.replace("2,1,100,60", "2,1,100,260"))
    with pytest.raises(ValueError, match=r"row 4 \(line 5\): seeker position .* outside the area"):
        replay(log, "ekf")


def test_write_then_read_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    k = 50
    seekers = np.column_stack([rng.uniform(0, 200, (k, 2)), rng.uniform(0, 2 * np.pi, k)])
    z = rng.uniform(0, 2 * np.pi, k)
    log = log_from_episode(seekers[:, None, :], z[:, None], targets=rng.uniform(0, 200, (k, 2)))
    path = tmp_path / "log.csv"
    write_log(path, log)
    back = read_log(path)
    assert np.array_equal(back.time, log.time)
    assert np.array_equal(back.pose[:, :2], seekers[:, :2])
    # degrees are chosen so that the radians come back bit for bit (nearly always)
    assert np.mean(back.bearing == z) > 0.8
    assert np.allclose(back.bearing, z, rtol=0, atol=1e-14)
    assert np.allclose(back.pose[:, 2], seekers[:, 2], rtol=0, atol=1e-14)


def run_env_episode(belief: str, seed: int, tmp_path: Path, **config):
    import multiseek
    from baselines.base import make
    from multiseek.rollout import rollout

    env = multiseek.parallel_env(belief=belief, **config)
    ctl = make("circle", env.config)
    rec = LogRecorder()
    episode = rollout(
        env,
        dict.fromkeys(env.seekers, ctl),
        seed=seed,
        record=True,
        on_step=lambda e: rec.record_simulator(e.simulator),
    )
    path = tmp_path / f"{belief}.csv"
    rec.write(path)
    return path, np.array(episode.estimates[1:])[:, 0]


@pytest.mark.parametrize("belief", ["particle", "ekf"])
def test_replaying_an_env_written_log_reproduces_the_env_estimates(
    belief: str, tmp_path: Path
) -> None:
    path, env_estimates = run_env_episode(belief, 11, tmp_path)
    log = read_log(path)
    assert log.target is not None and log.belief_seed is not None and log.config is not None
    assert log.n_steps == 100
    est = replay(log, belief)
    assert est.state.shape == env_estimates.shape == (100, 4)
    np.testing.assert_allclose(est.state, env_estimates, rtol=0, atol=1e-9)
    assert est.error is not None and np.all(np.isfinite(est.error))


def test_replay_of_two_seekers_and_outputs(tmp_path: Path) -> None:
    path, env_estimates = run_env_episode("particle", 5, tmp_path, n_seekers=2)
    log = read_log(path)
    assert len(log) == 200 and log.n_steps == 100
    est = replay(log, "particle")
    np.testing.assert_allclose(est.state, env_estimates, rtol=0, atol=1e-9)
    ekf = replay(log, "ekf")
    assert np.all(np.isfinite(ekf.state)) and np.all(np.isfinite(ekf.cov))
    out = tmp_path / "EST.csv"
    write_estimates(out, ekf)
    lines = out.read_text().splitlines()
    assert lines[0].startswith("time,n,e,vn,ve,std_n,std_e")
    assert "error" in lines[0] and len(lines) == 101
    png = tmp_path / "track.png"
    plot_track(log, ekf, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_track_command_writes_estimates_and_plot(tmp_path: Path) -> None:
    from multiseek.cli import main

    log_path = tmp_path / "LOG.csv"
    log_path.write_text(
        "time,seeker_n,seeker_e,heading_deg,bearing_deg\n"
        + "".join(f"{t},60,100,0,{(0.3 * t) % 360}\n" for t in range(1, 21))
    )
    out, png, js = tmp_path / "EST.csv", tmp_path / "t.png", tmp_path / "t.json"
    argv = [str(log_path), "--filter", "ekf", "--out", str(out), "--plot", str(png)]
    assert main(["track", *argv, "--json", str(js)]) == 0
    assert len(out.read_text().splitlines()) == 21
    assert png.stat().st_size > 0
    assert json.loads(js.read_text())["steps"] == 20
    bad = tmp_path / "BAD.csv"
    bad.write_text("time,seeker_n,seeker_e,heading_deg,bearing_deg\n1,60,100,0,720\n")
    assert main(["track", str(bad)]) == 2


def test_compare_filters_reports_both_filters(tmp_path: Path) -> None:
    from multiseek.cli import main

    js, png = tmp_path / "cf.json", tmp_path / "cf.png"
    assert main(["compare-filters", "--episodes", "2", "--json", str(js), "--plot", str(png)]) == 0
    data = json.loads(js.read_text())
    assert set(data["results"]) == {
        "particle",
        "regularised",
        "bootstrap",
        "particle_50k",
        "ekf",
        "ukf",
    }
    for figures in data["results"].values():
        for key in ("tracking_error", "tracking_error_settled", "nees_in_bounds", "update_us"):
            assert np.isfinite(figures[key]), key
        assert 0.0 <= figures["nees_in_bounds"] <= 1.0
    assert data["particle_replay_deviation_m"] < 1e-9
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_track_keeps_the_logs_times_and_names_a_bad_config_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from multiseek.cli import main

    times = [1700000000.0 + 0.5 * k for k in range(11)] + [1234.0625]
    log_path = tmp_path / "LOG.csv"
    log_path.write_text(
        "time,seeker_n,seeker_e,heading_deg,bearing_deg\n"
        + "".join(f"{t!r},60,100,0,{3.0 * k % 360}\n" for k, t in enumerate(sorted(times)))
    )
    out = tmp_path / "EST.csv"
    assert main(["track", str(log_path), "--filter", "ekf", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    written = [float(line.split(",")[0]) for line in out.read_text().splitlines()[1:]]
    assert written == sorted(times)  # every digit, epoch seconds included
    table = printed[printed.index("estimates") :]
    shown = [line.split()[1] for line in table.splitlines() if line.startswith("│")]
    assert shown[-1] == "1700000005.0" and shown.count("1700000005.0") == 1  # the last, once
    assert shown[0] == "1234.0625" and "1700000000.5" in shown
    bad = tmp_path / "BAD.csv"
    bad.write_text('# config={"foo": 1}\n' + log_path.read_text())
    assert main(["track", str(bad)]) == 2
    assert "unknown ScenarioConfig field(s): foo" in capsys.readouterr().err
    seed = tmp_path / "SEED.csv"
    seed.write_text("# belief_seed=abc\n" + log_path.read_text())
    assert main(["track", str(seed)]) == 2
    assert "belief_seed" in capsys.readouterr().err
