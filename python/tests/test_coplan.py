"""The Python package end to end: loading, planning, verifying, scheduling, plotting, pickling,
the GIL, the batch entry point, and agreement with the command line."""

import json
import os
import pathlib
import pickle
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import coplan

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
PAPER = SCENARIOS / "paper.toml"


@pytest.fixture(scope="module")
def paper():
    return coplan.load(PAPER)


@pytest.fixture(scope="module")
def paper_plan(paper):
    return coplan.plan(paper)


def without_seconds(plan_json: dict) -> dict:
    d = json.loads(json.dumps(plan_json))
    d.get("solver", {}).pop("seconds", None)
    d.get("solver", {}).pop("phase_seconds", None)
    return d


def straight_lines(s: coplan.Scenario) -> np.ndarray:
    g = s.geometry
    t = np.linspace(0.0, 1.0, s.steps + 1)[:, None]
    return np.array(
        [np.asarray(a["start"]) + t * (np.asarray(a["goal"]) - np.asarray(a["start"])) for a in g["agents"]]
    )


# --- loading -------------------------------------------------------------------------------


def test_load_path_dict_and_text_agree(paper):
    text = PAPER.read_text()
    from_text = coplan.loads(text, file="paper.toml")
    assert from_text.agents == paper.agents == ["r1", "r2", "r3"]
    assert (paper.dim, paper.steps) == (2, 40)
    assert paper.times[-1] == pytest.approx(paper.steps * paper.dt)
    import tomllib

    from_dict = coplan.load(tomllib.loads(text))
    assert from_dict.geometry == paper.geometry


def test_numpy_values_in_a_dict_scenario_load_and_a_nan_names_its_field():
    import tomllib

    d = tomllib.loads(PAPER.read_text())
    d["time"]["steps"] = np.int64(d["time"]["steps"])
    d["agents"][0]["start"] = np.array(d["agents"][0]["start"])
    d["motion"]["vmax"] = np.float32(d["motion"]["vmax"])
    assert coplan.load(d).geometry == coplan.load(PAPER).geometry
    d["agents"][1]["goal"] = [1.0, float("nan")]
    with pytest.raises(coplan.InputError, match=r"<dict>: agents\[1\]\.goal\[1\]: is not a finite number"):
        coplan.load(d)


def test_errors_pickle_as_the_same_class():
    import pickle

    try:
        coplan.loads("not toml [", file="t.toml")
    except coplan.InputError as e:
        back = pickle.loads(pickle.dumps(e))
        assert type(back) is coplan.InputError and str(back) == str(e)
    else:
        raise AssertionError("no InputError")
    assert type(pickle.loads(pickle.dumps(coplan.SolveError("x")))) is coplan.SolveError


def test_an_unbounded_tolerance_is_refused():
    s = coplan.load(PAPER)
    for tol in (float("inf"), 1e308, float("nan"), -1.0):
        with pytest.raises(coplan.InputError, match="tol"):  # the tolerance named
            coplan.plan(s, tol=tol)
    with pytest.raises(coplan.InputError, match="tol: "):
        coplan.verify(s, coplan.plan(s).trajectories, tol=1e308)


def test_bad_scenarios_raise_input_error_naming_file_and_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text().replace("vmax = 0.5", "vmax = -1.0", 1))
    with pytest.raises(coplan.InputError, match=r"bad\.toml: motion\.vmax"):
        coplan.load(bad)
    with pytest.raises(coplan.InputError, match="cannot read the file"):
        coplan.load(tmp_path / "missing.toml")
    yaml = tmp_path / "s.yaml"
    yaml.write_text("name: x\n")
    with pytest.raises(coplan.InputError, match=r"unsupported scenario format `\.yaml`"):
        coplan.load(yaml)
    with pytest.raises(coplan.InputError, match="<dict>"):
        coplan.load({"name": "x", "time": {"horizon": float("nan")}})
    with pytest.raises(ValueError):  # InputError is a ValueError
        coplan.loads("not toml [", file="t.toml")
    with pytest.raises(TypeError):
        coplan.load(42)


# --- planning and verifying ------------------------------------------------------------------


def test_plan_is_secure_and_the_verifier_agrees(paper, paper_plan):
    p = paper_plan
    assert p.verdict == "secure" and p.secure
    assert p.trajectories.shape == (3, paper.steps + 1, 2)
    assert p.trajectories.dtype == np.float64
    assert np.array_equal(p.times, paper.times)
    assert p.margins["free"] > 0 and p.margins["speed"] >= -1e-4
    # the independent verifier, from the scenario and the numbers alone
    again = coplan.verify(paper, p.trajectories)
    assert again.verdict == "secure"
    assert again.margins["free"] == pytest.approx(p.margins["free"], abs=1e-12)
    # every start and goal as the scenario says
    g = paper.geometry
    for i, a in enumerate(g["agents"]):
        assert np.allclose(p.trajectories[i, 0], a["start"], atol=1e-4)
        assert np.allclose(p.trajectories[i, -1], a["goal"], atol=1e-4)


def test_straight_lines_are_attackable_with_witnesses(paper):
    r = coplan.verify(paper, straight_lines(paper))
    assert r.verdict in ("attackable", "violated")
    assert not r.secure
    free = r.attacks_in("free")
    assert free and all(len(a["witness"]) >= 2 for a in free)
    assert r.margins["free"] < 0


def test_a_plan_without_observations_is_verified_as_it_is(paper, paper_plan, tmp_path):
    data = dict(paper_plan.data)
    for key in ("observations", "reachability", "solver"):
        data.pop(key, None)
    path = tmp_path / "other_planner.json"
    path.write_text(json.dumps(data))
    r = coplan.verify(paper, path)
    assert r.verdict == "secure"


def test_moved_points_break_the_verdict(paper, paper_plan):
    tr = paper_plan.trajectories.copy()
    tr[0, 10] += np.array([3.0, 0.0])  # one step far too long
    r = coplan.verify(paper, tr)
    assert r.verdict == "violated"
    assert any(c["kind"] == "speed" for c in r.failures)


def test_plan_file_round_trip_and_cli_agreement(paper, paper_plan, tmp_path):
    out = tmp_path / "plan.json"
    paper_plan.save(out)
    assert json.loads(out.read_text()) == paper_plan.data
    assert coplan.verify(paper, out).verdict == "secure"
    cli = os.environ.get("COPLAN_CLI") or shutil.which("coplan") or ROOT / "target/release/coplan"
    if not pathlib.Path(cli).exists():
        pytest.skip("no coplan binary (cargo build --release, or set COPLAN_CLI)")
    cli_out = tmp_path / "cli.json"
    subprocess.run([cli, "plan", PAPER, "-o", cli_out, "-q"], check=True, capture_output=True)
    assert without_seconds(json.loads(cli_out.read_text())) == without_seconds(paper_plan.data)
    verdict = subprocess.run(
        [cli, "verify", PAPER, out, "--json"], capture_output=True, text=True, check=True
    )
    assert json.loads(verdict.stdout) == coplan.verify(paper, out).data


def test_plans_are_deterministic(paper, paper_plan):
    again = coplan.plan(paper)
    assert without_seconds(again.data) == without_seconds(paper_plan.data)


def test_options_and_their_errors(paper, paper_plan):
    p = coplan.plan(paper, formulation="paper", max_iterations=3000)
    assert p.solver["formulation"] == "paper"
    off = coplan.plan(paper, reachability=False)
    assert off.solver["reachability"] is False
    with pytest.raises(coplan.InputError, match="formulation"):
        coplan.plan(paper, formulation="bogus")
    with pytest.raises(coplan.InputError, match="tolerance"):
        coplan.plan(paper, tol=-1.0)
    with pytest.raises(coplan.InputError, match="init"):
        coplan.plan(paper, init=np.zeros((2, paper.steps + 1, 2)))
    with pytest.raises(coplan.InputError, match=r"init: agents\[0\]\.trajectory"):
        coplan.plan(paper, init=np.zeros((3, 5, 2)))
    with pytest.raises(coplan.InputError, match="trajectories"):
        coplan.verify(paper, np.zeros((3, 2)))


def test_warm_start_from_a_plan(paper, paper_plan):
    warm = coplan.plan(paper, init=paper_plan)
    assert warm.verdict == "secure"
    assert warm.solver["objective"] <= paper_plan.solver["objective"] * (1 + 1e-3)


def test_progress_callback_and_its_exception(paper):
    seen = []
    coplan.plan(paper, progress=seen.append)
    assert seen and {"phase", "iteration", "primal", "objective"} <= set(seen[0])

    def fail(_):
        raise KeyError("stop")

    with pytest.raises(KeyError):
        coplan.plan(paper, progress=fail)


def test_the_gil_is_released_during_a_solve(paper):
    done = []
    worker = threading.Thread(target=lambda: done.append(coplan.plan(paper, formulation="paper")))
    worker.start()
    ticks = 0
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert done and done[0].verdict == "secure"
    # with the GIL held for the whole solve this thread would tick once or twice
    assert ticks >= 5


# --- schedule, pickling, figures -------------------------------------------------------------


def test_schedule_on_the_grid():
    s = coplan.load(SCENARIOS / "paper_unscheduled.toml")
    sch = coplan.schedule(s)
    assert sch.found and sch.co_observations
    assert sch.trajectories.shape == (len(s.agents), s.steps + 1, s.dim)
    p = coplan.plan(s)
    assert p.schedule_step == "planned" and p.schedule is not None
    assert p.verdict == "secure"
    # the verifier rebuilds the same schedule from the scenario alone
    assert coplan.verify(s, p.trajectories).verdict == "secure"
    # a time limit that stops the search is no answer and no proof
    stopped = coplan.schedule(s, time_limit=1e-9)
    assert not stopped.found and stopped.data["stopped"]
    with pytest.raises(coplan.InputError, match="time_limit"):
        coplan.schedule(s, time_limit=0)


def test_pickles(paper, paper_plan):
    s = pickle.loads(pickle.dumps(paper))
    assert s.geometry == paper.geometry
    p = pickle.loads(pickle.dumps(paper_plan))
    assert np.array_equal(p.trajectories, paper_plan.trajectories)
    assert p.verdict == "secure"


def test_plot_draws_every_agent(paper_plan, tmp_path):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    ax = paper_plan.plot()
    labels = [line.get_label() for line in ax.get_lines()]
    assert all(name in labels for name in paper_plan.agents)
    assert ax.get_xlabel() == "x (m)"
    assert len(ax.patches) >= len(paper_plan.data["reachability"])
    out = tmp_path / "plan.png"
    ax.figure.savefig(out)
    assert out.stat().st_size > 10_000


def test_coplan_figures(paper_plan):
    svg = paper_plan.figure("svg")
    assert svg.startswith("<svg") or "<svg" in svg[:200]
    assert "<canvas" in paper_plan.figure("html") or "<svg" in paper_plan.figure("html")
    with pytest.raises(coplan.InputError):
        paper_plan.figure("png")


def test_example_script_reproduces_the_paper_figure(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "paper.png"
    run = subprocess.run(
        [sys.executable, ROOT / "examples" / "paper_figure.py", out], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    assert "secure" in run.stdout and out.stat().st_size > 10_000


# --- many scenarios ------------------------------------------------------------------------


def test_plan_many_on_threads_matches_single_plans(paper, paper_plan):
    ten = SCENARIOS / "ten_agents.toml"
    plans = coplan.plan_many([paper, ten], ray=False, workers=2)
    assert [p.scenario.name for p in plans] == [paper.name, coplan.load(ten).name]
    assert without_seconds(plans[0].data) == without_seconds(paper_plan.data)
    assert all(p.verdict == "secure" for p in plans)


def test_plan_many_on_a_local_ray_instance(paper, paper_plan):
    if os.environ.get("COPLAN_REQUIRE_RAY"):
        import ray
    else:
        ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        variants = []
        for vmax in (0.5, 0.6):
            text = PAPER.read_text().replace("vmax = 0.5", f"vmax = {vmax}", 1)
            variants.append(coplan.loads(text, file=f"paper-vmax-{vmax}.toml"))
        assert coplan._use_ray(None)  # Ray is running: plan_many uses it without asking
        plans = coplan.plan_many(variants)
        assert len(plans) == 2
        assert without_seconds(plans[0].data) == without_seconds(paper_plan.data)
        local = coplan.plan(variants[1])
        assert without_seconds(plans[1].data) == without_seconds(local.data)
    finally:
        ray.shutdown()


def test_stubs_cover_the_native_module():
    stub = (pathlib.Path(coplan.__file__).parent / "_coplan.pyi").read_text()
    native = [n for n in dir(coplan._coplan) if not n.startswith("_")]
    missing = [n for n in native if f"def {n}(" not in stub and f"class {n}" not in stub]
    assert not missing, missing


def test_twelve_agents_get_twelve_colours():
    pytest.importorskip("matplotlib")
    from coplan._plot import agent_colour

    colours = {tuple(round(c, 4) for c in agent_colour(i)[:3]) for i in range(12)}
    assert len(colours) == 12


def test_an_unpickled_plan_equals_the_original_and_stays_read_only(paper):
    p = coplan.plan(paper)
    back = pickle.loads(pickle.dumps(p))
    assert back == p and back.scenario == paper
    assert not back.trajectories.flags.writeable
    with pytest.raises(ValueError):
        back.trajectories[0, 0, 0] = 1.0
    assert all(isinstance(c["margin"], float) for c in p.report.checks)


def test_plot_into_a_subplot_keeps_its_legend_inside_and_names_the_zones(paper_plan):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 5))
    ax = paper_plan.plot(ax=left)
    assert ax is left
    fig.canvas.draw()
    legend = left.get_legend().get_window_extent()
    box = left.get_window_extent()
    assert box.x0 - 1 <= legend.x0 and legend.x1 <= box.x1 + 1, "the legend stays in its axes"
    texts = {t.get_text() for t in left.texts}
    assert {"zone1", "zone2", "zone3"} <= texts, texts
    plt.close(fig)


def test_ctrl_c_during_a_solve_stops_it_with_keyboard_interrupt(paper):
    import signal

    calls = []

    def progress(p):
        calls.append(p["iteration"])
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C would

    # the solve runs in a worker thread; the main thread gets the interrupt, sets the stop
    # flag and raises once the solve has ended (that the flag stops ADMM, the refinement and
    # the retries is tests/solver_status.rs: a_stop_flag_ends_the_run_early). Python's own
    # Ctrl-C handler is installed for the test: a process started in the background by a
    # shell without job control (`.ci/run &`) inherits SIGINT ignored, and Python then keeps
    # it ignored, so the signal would never become a KeyboardInterrupt
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            coplan.plan(paper, progress=progress)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert calls
    assert coplan.plan(paper).secure, "the next plan runs as usual"


# --- the command line's tools from Python -----------------------------------------------------


def _write(path, text):
    path.write_text(text)
    return path


def _cli_exe():
    exe = os.environ.get("COPLAN_CLI") or shutil.which("coplan") or ROOT / "target/release/coplan"
    if not pathlib.Path(exe).exists():
        pytest.skip("no coplan binary (cargo build --release, or set COPLAN_CLI)")
    return exe


def cli(*args):
    return subprocess.run(
        [_cli_exe(), *map(str, args)], capture_output=True, text=True, check=True
    ).stdout


def test_export_csv_and_ros_path_equal_the_command_line(paper, paper_plan, tmp_path):
    plan_file = tmp_path / "plan.json"
    paper_plan.save(plan_file)
    out = tmp_path / "plan.csv"
    text = paper_plan.export_csv(out)
    assert out.read_text() == text
    rows = text.strip().splitlines()
    assert len(rows) == 1 + len(paper.agents) * (paper.steps + 1)
    assert text == cli("export", PAPER, plan_file, "--csv")
    paths = paper_plan.to_ros_path(frame="floor")
    assert paths == json.loads(cli("export", PAPER, plan_file, "--ros-path", "--frame", "floor"))
    first = next(iter(paths.values())) if isinstance(paths, dict) else paths[0]
    assert "floor" in json.dumps(first)


def test_to_dataframe_has_a_row_per_agent_and_step(paper_plan):
    pd = pytest.importorskip("pandas")
    df = paper_plan.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    n_agents, n_points, dim = paper_plan.trajectories.shape
    assert len(df) == n_agents * n_points
    assert list(df.columns) == ["agent", "step", "t", "x", "y"][: 3 + dim]
    row = df[(df.agent == paper_plan.agents[1]) & (df.step == 7)].iloc[0]
    assert row.x == paper_plan.trajectories[1, 7, 0] and row.t == paper_plan.times[7]


def test_generate_plants_a_secure_plan_and_equals_the_command_line(tmp_path):
    g = coplan.generate("lanes", seed=3)
    assert g.planted.shape == (len(g.scenario.agents), g.scenario.steps + 1, g.scenario.dim)
    # the planted plan file (its observation steps are claims the verifier checks) is secure
    planted = tmp_path / "planted.json"
    planted.write_text(json.dumps(g.planted_plan))
    assert coplan.verify(g.scenario, planted).secure
    out = subprocess.run(
        [_cli_exe(), "verify", _write(tmp_path / "g.toml", g.toml), planted],
        capture_output=True,
    )
    assert out.returncode == 0, out.stderr
    assert g.toml == cli("generate", "lanes", "--seed", 3)
    with pytest.raises(coplan.InputError, match="family"):
        coplan.generate("no-such-family")


def test_import_map_equals_the_command_line_and_merges(tmp_path):
    # a 6 x 4 map at 0.5 m with one occupied 2 x 2 block
    pixels = bytearray([254] * 24)
    for r, c in [(1, 2), (1, 3), (2, 2), (2, 3)]:
        pixels[r * 6 + c] = 0
    (tmp_path / "m.pgm").write_bytes(b"P5\n6 4\n255\n" + bytes(pixels))
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.5\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    text = coplan.import_map(tmp_path / "m.yaml", prefix="rack")
    assert text == cli("import-map", tmp_path / "m.yaml", "--prefix", "rack")
    assert text.count("rack") == 1 and "boundary" in text
    base = tmp_path / "robots.toml"
    base.write_text(
        'name = "floor"\n[time]\nhorizon = 4.0\nsteps = 8\n[motion]\nvmax = 1.0\n'
        '[[agents]]\nname = "r1"\nstart = [0.25, 0.25]\ngoal = [2.75, 0.25]\n'
    )
    merged = coplan.loads(coplan.import_map(tmp_path / "m.yaml", into=base))
    assert merged.agents == ["r1"] and len(merged.geometry["obstacles"]) == 1
    with pytest.raises(coplan.InputError, match="unknown"):
        coplan.import_map(tmp_path / "m.yaml", unknown="maybe")
    with pytest.raises(coplan.InputError, match="coarsen"):
        coplan.import_map(tmp_path / "m.yaml", coarsen=0)


# --- the runtime monitor ----------------------------------------------------------------------


def test_monitor_raises_the_missed_observation_and_the_reachable_zone(paper, paper_plan):
    m = coplan.Monitor(paper, plan=paper_plan, deviation=0.5)
    # nothing reported until t = 15: r1's meeting with r2 (window ending at 8 s) was missed
    alarms = m.report(15.0, "sensor:0", "r3", [5.7, 0.9])
    missed = [a for a in alarms if a["kind"] == "missed" and "schedule[0]" in a["entry"]]
    assert {a["agent"] for a in missed} == {"r1", "r2"}
    assert all(a["line"].startswith("ALARM") for a in alarms)
    assert set(missed[0]["earliest_reach"]) == {z["name"] for z in paper.geometry["forbidden"]}
    # r1 seen at a zone's edge: the zone was within its reach since its start
    edge = paper.geometry["forbidden"][0]["zone"]["vertices"][0]
    alarms = m.report(16.0, "r2", "r1", edge)
    kinds = {a["kind"] for a in alarms}
    assert "reachable" in kinds and "deviation" in kinds, alarms
    confirmed, scheduled, raised = m.summary
    assert scheduled > confirmed and raised >= 4
    with pytest.raises(coplan.InputError, match="time order"):
        m.report(1.0, "r2", "r1", [0.0, 0.0])
    with pytest.raises(coplan.InputError, match="observer"):
        m.report(20.0, "r9", "r1", [0.0, 0.0])


def test_the_honest_stream_of_a_plan_raises_nothing(paper, paper_plan, tmp_path):
    plan_file = tmp_path / "plan.json"
    paper_plan.save(plan_file)
    stream = cli("export", PAPER, plan_file, "--reports").splitlines()
    m = coplan.Monitor(paper, plan=paper_plan)
    for row in stream[1:]:
        t, observer, agent, *xy = row.split(",")
        assert m.report(float(t), observer, agent, [float(v) for v in xy]) == []
    assert m.finish(paper.steps * paper.dt) == []
    confirmed, scheduled, alarms = m.summary
    assert confirmed == scheduled and alarms == 0


def test_monitor_takes_names_with_commas():
    s = coplan.loads(
        'name = "commas"\n[time]\nhorizon = 4.0\nsteps = 4\n[motion]\nvmax = 1.0\n'
        '[world]\nboundary = [[0, 0], [4, 0], [4, 4], [0, 4]]\n'
        '[[agents]]\nname = "r,1"\nstart = [0.5, 0.5]\ngoal = [3.5, 0.5]\n'
        '[[agents]]\nname = "r2"\nstart = [0.5, 1.0]\ngoal = [3.5, 1.0]\n'
        '[[schedule]]\nagents = ["r,1", "r2"]\nwindow = [1.0, 3.0]\n'
    )
    m = coplan.Monitor(s)
    assert m.report(2.0, "r2", "r,1", [2.0, 0.5]) == []
    assert m.report(2.0, "r,1", "r2", [2.0, 1.0]) == []
    assert m.finish(4.0) == [] and m.summary == (2, 2, 0)
    with pytest.raises(coplan.InputError, match="coordinates"):
        m.report(4.0, "r2", "r,1", [1.0])


def test_a_plan_shows_itself_in_jupyter_as_the_html_figure(paper_plan):
    import html

    shown = paper_plan._repr_html_()
    assert shown.startswith("<iframe") and shown.endswith("</iframe>")
    page = html.unescape(shown.split('srcdoc="', 1)[1].rsplit('"', 1)[0])
    # the page inside is coplan's own HTML figure, whole
    assert page == paper_plan.figure("html")


def test_the_choices_of_plan_are_literal_types():
    import typing

    hints = typing.get_type_hints(coplan.plan)
    assert set(typing.get_args(typing.get_args(hints["formulation"])[0])) == {"paper", "focal"}
    assert set(typing.get_args(typing.get_args(hints["decomposition"])[0])) == {
        "auto",
        "coupled",
        "per_agent",
    }
    # every value the type names is one the planner takes
    for d in typing.get_args(coplan.Decomposition):
        coplan.plan(coplan.load(PAPER), decomposition=d, max_iterations=5)
