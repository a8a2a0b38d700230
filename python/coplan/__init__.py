"""coplan: secure multi-robot trajectory planning with co-observation schedules and
ellipsoidal reachability constraints (Yang & Tron), from Python.

The native module does the work (the same library calls as the ``coplan`` command line, with
the GIL released during solves); this module gives it numpy arrays and objects::

    import coplan
    s = coplan.load("scenarios/paper.toml")
    p = coplan.plan(s)
    p.verdict, p.margins["free"], p.trajectories.shape   # 'secure', 0.00038..., (3, 41, 2)
    coplan.verify(s, p.trajectories).secure               # the independent verifier: True

Errors raise :class:`InputError` (a ``ValueError``; the message names the file, the field and
the problem, as the command line prints it) or :class:`SolveError` (a ``RuntimeError``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Literal, Mapping, Optional, Sequence, Union

import numpy as np

from . import _coplan
from ._coplan import InputError, SolveError

__version__ = _coplan.__version__

__all__ = [
    "Decomposition",
    "Formulation",
    "Generated",
    "InputError",
    "Monitor",
    "Plan",
    "Report",
    "Scenario",
    "Schedule",
    "SolveError",
    "generate",
    "import_map",
    "load",
    "loads",
    "plan",
    "plan_many",
    "schedule",
    "verify",
]

PathLike = Union[str, "os.PathLike[str]"]
#: The reachability map of :func:`plan` (``coplan plan --formulation``).
Formulation = Literal["paper", "focal"]
#: How ADMM's x-update and the refinement's SOCPs treat the agents (``coplan plan
#: --decomposition``).
Decomposition = Literal["auto", "coupled", "per_agent"]


class Scenario:
    """A validated scenario. Make one with :func:`load` or :func:`loads`.

    Pickles as its source text, so it travels to Ray workers and subprocesses.
    """

    def __init__(self, native: "_coplan.NativeScenario"):
        self._native = native

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._native.name

    @property
    def dim(self) -> int:
        """The spatial dimension, 2 or 3."""
        return self._native.dim

    @property
    def steps(self) -> int:
        """The number of time steps; trajectories have ``steps + 1`` points."""
        return self._native.steps

    @property
    def dt(self) -> float:
        """The time step, seconds."""
        return self._native.dt

    @property
    def agents(self) -> list[str]:
        """The agents' names, in scenario order (the first axis of every trajectory array)."""
        return list(self._native.agent_names)

    @property
    def times(self) -> np.ndarray:
        """The time of every point, ``(steps + 1,)``, seconds."""
        return np.arange(self.steps + 1, dtype=float) * self.dt

    @property
    def has_schedule(self) -> bool:
        """Whether the scenario gives its own ``[[schedule]]`` (else the grid planner makes one)."""
        return self._native.has_schedule

    @property
    def warnings(self) -> list:
        """What the scenario allows but probably does not mean, one sentence each."""
        return list(self._native.warnings())

    @property
    def geometry(self) -> dict:
        """Boundary, obstacles, forbidden zones, agents, waypoints and sensors, for plotting."""
        return json.loads(self._native.geometry_json())

    def __reduce__(self):
        text, file, is_json = self._native.source
        return (_scenario_from_source, (text, file, is_json))

    def __eq__(self, other: object) -> bool:
        """Scenarios read from the same text (and file name) are equal: a pickled one too."""
        if not isinstance(other, Scenario):
            return NotImplemented
        return tuple(self._native.source) == tuple(other._native.source)

    def __hash__(self) -> int:
        return hash(tuple(self._native.source))

    def __repr__(self) -> str:
        return (
            f"<coplan.Scenario {self.name!r}: {len(self.agents)} agents, {self.steps} steps "
            f"of {self.dt:g} s, {self.dim}-D>"
        )


def _scenario_from_source(text: str, file: str, is_json: bool) -> Scenario:
    return Scenario(_coplan.load_scenario(text, file, is_json))


def _interruptible(solve: Callable[[Any], Any]) -> Any:
    """``solve(stop)`` in a worker thread while this thread waits, so that Ctrl-C (delivered to
    the main thread) sets ``stop`` and the solve ends early; then ``KeyboardInterrupt`` is
    raised. Called from another thread, it runs ``solve`` right there."""
    import threading

    stop = _coplan.StopFlag()
    if threading.current_thread() is not threading.main_thread():
        return solve(stop)
    out: dict = {}

    def work():
        try:
            out["value"] = solve(stop)
        except BaseException as e:  # handed to the caller below
            out["error"] = e

    worker = threading.Thread(target=work, name="coplan-plan", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.05)
    except KeyboardInterrupt:
        stop.set()
        worker.join()
        raise
    if "error" in out:
        raise out["error"]
    return out["value"]


def _plain(value: Any) -> Any:
    """numpy numbers and arrays (anything with ``tolist``) as plain Python values, for JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


def _non_finite_field(value: Any, path: str = "") -> Optional[str]:
    """The scenario field (``agents[0].start``) of the first NaN or infinity in a dict scenario."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            found = _non_finite_field(v, f"{path}.{k}" if path else str(k))
            if found is not None:
                return found
        return None
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            found = _non_finite_field(v, f"{path}[{i}]")
            if found is not None:
                return found
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return path or "-"
    return None


def load(source: Union[Scenario, PathLike, Mapping[str, Any]]) -> Scenario:
    """A scenario from a file (TOML, or JSON by a ``.json`` extension), a dict in the scenario
    format (``docs/formats.md``), or a :class:`Scenario` (returned as is)."""
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        bad = _non_finite_field(source)
        if bad is not None:
            raise InputError(f"<dict>: {bad}: is not a finite number")
        try:
            text = json.dumps(source, allow_nan=False, default=_plain)
        except (TypeError, ValueError) as e:
            raise InputError(f"<dict>: -: cannot be written as JSON: {e}") from None
        return Scenario(_coplan.load_scenario(text, "<dict>", True))
    if isinstance(source, (str, os.PathLike)):
        return Scenario(_coplan.load_scenario_file(os.fspath(source)))
    raise TypeError(
        f"coplan.load takes a path, a dict or a Scenario, not {type(source).__name__}"
    )


def loads(text: str, *, format: str = "toml", file: str = "<string>") -> Scenario:
    """A scenario from its text; ``format`` is ``"toml"`` or ``"json"``; ``file`` names it in
    error messages."""
    if format not in ("toml", "json"):
        raise InputError(f"{file}: -: format is {format!r}, expected 'toml' or 'json'")
    return Scenario(_coplan.load_scenario(text, file, format == "json"))


@dataclass
class Report:
    """The independent verifier's findings (``coplan verify --json``).

    ``verdict`` is ``"secure"``, ``"attackable"`` (an undetected attack exists in the verdict's
    model) or ``"violated"`` (some constraint fails). ``margins`` holds the worst margin, metres,
    of each check kind (``speed``, ``boundary``, ``obstacle``, ...) and of each attacker model
    (``free``, ``obstacles``, ``strict``); negative means violated or attackable.
    """

    data: dict

    @property
    def secure(self) -> bool:
        """Every constraint met and no undetected attack in the verdict's model."""
        return bool(self.data["constraints_ok"] and self.data["secure"])

    @property
    def constraints_ok(self) -> bool:
        """Every constraint met."""
        return bool(self.data["constraints_ok"])

    @property
    def verdict(self) -> str:
        """``secure``, ``attackable`` or ``violated``."""
        if not self.data["constraints_ok"]:
            return "violated"
        return "secure" if self.data["secure"] else "attackable"

    @property
    def checks(self) -> list[dict]:
        """Every constraint check: ``kind``, ``label``, ``margin`` (metres; ``inf`` where the
        JSON has no finite one, as for a check with nothing to constrain), ``ok``."""
        return [dict(c, margin=_number(c["margin"])) for c in self.data["checks"]]

    @property
    def failures(self) -> list:
        """The checks that fail."""
        return [c for c in self.checks if not c["ok"]]

    @property
    def intervals(self) -> list:
        """Every reachability interval between two observations of an agent, with its margins."""
        return self.data["intervals"]

    @property
    def attacks(self) -> list:
        """Every undetected attack found, in every model, with its timed witness path."""
        return self.data["attacks"]

    def attacks_in(self, model: str) -> list:
        """The attacks found in one attacker model: ``free`` (the paper's, the verdict's),
        ``obstacles`` or ``strict``."""
        return [a for a in self.attacks if a["model"] == model]

    @property
    def margins(self) -> dict[str, float]:
        """The worst margin of each check kind and attacker model, metres."""
        out: dict = {}
        for c in self.checks:
            m = _number(c["margin"]) + 0.0  # no -0.0
            out[c["kind"]] = min(out.get(c["kind"], np.inf), m)
        for model, key in (
            ("free", "margin_free"),
            ("obstacles", "margin_obstacles"),
            ("strict", "margin_strict"),
        ):
            out[model] = min((_number(i[key]) for i in self.intervals), default=np.inf)
        return out

    def __repr__(self) -> str:
        m = self.margins
        return (
            f"<coplan.Report {self.verdict}: {len(self.checks)} checks, "
            f"{len(self.failures)} failed, {len(self.intervals)} intervals, "
            f"free-space margin {m['free']:+.4g} m, {len(self.attacks_in('free'))} attacks in "
            f"free space ({len(self.attacks)} in all models)>"
        )


def _number(v: Optional[float]) -> float:
    """JSON writes non-finite margins as null; a missing margin is no constraint: +inf."""
    return np.inf if v is None else float(v)


@dataclass(eq=False)
class Plan:
    """A plan: trajectories and the verifier's report on them (``coplan plan``'s plan file).

    Two plans are equal when their scenario, plan file, schedule and schedule step are; a plan
    pickles as itself, its ``trajectories`` read-only again."""

    scenario: Scenario
    data: dict
    report: Report
    schedule: Optional[dict] = None
    schedule_step: str = "given"
    trajectories: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.trajectories = np.array(
            [a["trajectory"] for a in self.data["agents"]], dtype=float
        ).reshape(len(self.data["agents"]), self.scenario.steps + 1, self.scenario.dim)
        self.trajectories.setflags(write=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plan):
            return NotImplemented
        return (self.scenario, self.data, self.schedule, self.schedule_step) == (
            other.scenario,
            other.data,
            other.schedule,
            other.schedule_step,
        )

    __hash__ = None  # type: ignore[assignment]  (mutable data)

    def __reduce__(self):
        return (Plan, (self.scenario, self.data, self.report, self.schedule, self.schedule_step))

    @property
    def times(self) -> np.ndarray:
        """The time of every point, ``(steps + 1,)``, seconds."""
        return self.scenario.times

    @property
    def agents(self) -> list[str]:
        """The agents' names, the first axis of :attr:`trajectories`."""
        return [a["name"] for a in self.data["agents"]]

    @property
    def verdict(self) -> str:
        """``secure``, ``attackable`` or ``violated`` (the independent verifier's)."""
        return self.report.verdict

    @property
    def secure(self) -> bool:
        """Every constraint met and no undetected attack (free-space model, the paper's)."""
        return self.report.secure and self.schedule_step != "infeasible"

    @property
    def margins(self) -> dict[str, float]:
        """The worst margin of each check kind and attacker model, metres (see :class:`Report`)."""
        return self.report.margins

    @property
    def solver(self) -> dict:
        """The optimizer's summary (iterations, seconds, objective, status, diagnosis, ...)."""
        return self.data.get("solver", {})

    @property
    def observations(self) -> list:
        """The observations the plan realizes: ``agent``, ``by`` (an agent or ``sensor:K``), ``step``."""
        return self.data.get("observations", [])

    def to_json(self) -> str:
        """The plan file's text (``coplan-plan/1``, as ``coplan plan -o`` writes it)."""
        return json.dumps(self.data, indent=2) + "\n"

    def save(self, path: PathLike) -> None:
        """Writes the plan file (atomically: a temporary file, then a rename)."""
        path = os.fspath(path)
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(self.to_json())
        os.replace(tmp, path)

    def export_csv(self, path: Optional[PathLike] = None) -> str:
        """The plan as CSV rows (``coplan export --csv``: agent, step, time, coordinates);
        written to ``path`` too when given. Returns the text."""
        text = _coplan.export_plan(self.scenario._native, self.to_json(), "csv", "")
        if path is not None:
            _write_text(path, text)
        return text

    def to_ros_path(self, frame: str = "map") -> dict:
        """One ROS 2 ``nav_msgs/Path`` per agent in frame ``frame``, as ``coplan export
        --ros-path`` writes them (a dict of message dicts, ready for ``json.dump`` or a
        message converter)."""
        return json.loads(_coplan.export_plan(self.scenario._native, self.to_json(), "ros_path", frame))

    def to_dataframe(self):
        """The trajectories as a pandas DataFrame, one row per agent and step: ``agent``,
        ``step``, ``t`` (seconds), ``x``, ``y`` (and ``z`` in 3-D). Needs pandas (not a
        dependency of coplan: ``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Plan.to_dataframe needs pandas: pip install pandas") from e
        n_agents, n_points, dim = self.trajectories.shape
        columns = {
            "agent": np.repeat(np.array(self.agents, dtype=object), n_points),
            "step": np.tile(np.arange(n_points), n_agents),
            "t": np.tile(self.times, n_agents),
        }
        for k, axis in enumerate("xyz"[:dim]):
            columns[axis] = self.trajectories[:, :, k].reshape(-1)
        return pd.DataFrame(columns)

    def verify(self, *, tol: float = 1e-4, strict: bool = False) -> Report:
        """Audits these trajectories again from the scenario alone."""
        return verify(self.scenario, self.trajectories, tol=tol, strict=strict)

    def figure(self, format: str = "svg") -> str:
        """coplan's own figure of the plan: ``svg`` or ``html`` text."""
        if format not in ("svg", "html"):
            raise InputError(f"figure: -: format is {format!r}, expected 'svg' or 'html'")
        data = _coplan.render(self.scenario._native, self.to_json(), format)
        return bytes(data).decode("utf-8")

    def _repr_html_(self) -> str:
        """Jupyter shows a plan as coplan's HTML figure (animated, with the 3-D view for 3-D
        scenarios), inside an iframe so that its page and script stay its own."""
        import html as html_module

        page = self.figure("html")
        return (
            '<iframe style="width: 100%; height: 640px; border: none" '
            f'title="coplan plan: {html_module.escape(self.scenario.name)}" '
            f'srcdoc="{html_module.escape(page, quote=True)}"></iframe>'
        )

    def plot(self, ax=None, *, ellipses: bool = True, observations: bool = True):
        """Draws the plan on a matplotlib axes (a new figure when ``ax`` is None) and returns
        the axes. 3-D scenarios are drawn from above (x, y)."""
        from ._plot import plot_plan

        return plot_plan(self, ax, ellipses=ellipses, observations=observations)

    def __repr__(self) -> str:
        s = self.solver
        return (
            f"<coplan.Plan {self.scenario.name!r}: {self.verdict}, "
            f"objective {s.get('objective', float('nan')):.6g}, "
            f"{s.get('iterations', 0)} iterations, {s.get('seconds', 0.0):.2f} s>"
        )


def _write_text(path: PathLike, text: str) -> None:
    """Writes ``text`` to ``path`` atomically (a temporary file, then a rename)."""
    path = os.fspath(path)
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


@dataclass(frozen=True)
class Generated:
    """A generated scenario and the plan planted in it (``coplan generate``): ``scenario``,
    ``planted`` (``(agents, steps + 1, dim)`` trajectories that are secure by construction),
    ``toml`` (the scenario file's text) and ``planted_plan`` (the planted plan file, a dict)."""

    scenario: Scenario
    planted: np.ndarray
    toml: str
    planted_plan: dict


def generate(family: str, seed: int = 0) -> Generated:
    """A scenario of a generated ``family`` (``corridor``, ``lanes``, ``patrol``, ``sensors``,
    ``passage``, ``drones3d``, ``exploration``, ``fixed-windows``, ``wide-windows``, ``walls``,
    ``floors``) built around a planted secure plan, as ``coplan generate FAMILY --seed N``."""
    toml_text, plan_text = _coplan.generate_scenario(family, int(seed))
    s = loads(toml_text, file=f"{family}-{seed}.toml")
    planted_plan = json.loads(plan_text)
    planted = np.array([a["trajectory"] for a in planted_plan["agents"]], dtype=float)
    planted.setflags(write=False)
    return Generated(scenario=s, planted=planted, toml=toml_text, planted_plan=planted_plan)


def import_map(
    map: PathLike,
    *,
    into: Optional[PathLike] = None,
    unknown: Literal["obstacle", "free"] = "obstacle",
    coarsen: int = 1,
    prefix: str = "map",
) -> str:
    """A ROS ``map_server`` map (``map.yaml`` with its PGM or PNG image) as scenario TOML, as
    ``coplan import-map``: the boundary and one box obstacle per rectangle of occupied cells,
    merged into the scenario file ``into`` when given. ``unknown`` says how unknown cells
    count, ``coarsen`` merges K x K cells first, ``prefix`` names the obstacles. Returns the
    TOML text (``coplan.loads`` reads it)."""
    base = None
    if into is not None:
        into = os.fspath(into)
        with open(into, encoding="utf-8") as f:
            base = (f.read(), into)
    return _coplan.import_map(
        os.fspath(map), into=base, unknown=unknown, coarsen=int(coarsen), prefix=prefix
    )


class Monitor:
    """The runtime monitor (``coplan monitor``, docs/monitor.md): feed it sightings in time
    order, get alarms as soon as they are known.

    ``Monitor(scenario, plan=None, deviation=None)``: ``plan`` (a :class:`Plan`) is needed for
    the deviation alarm (``deviation`` metres). ``report(t, observer, agent, position)`` takes
    one sighting (``observer`` an agent's name, ``"sensor:K"``, a sensor's name or ``"base"``)
    and returns the alarms it makes known, each a dict (``t``, ``agent``, ``kind``:
    ``missed`` / ``reachable`` / ``deviation`` with its fields, ``last_confirmed``,
    ``earliest_reach`` per zone, and ``line``, what the command line prints). ``finish(t)``
    ends the stream; ``summary`` is ``(confirmed, scheduled, alarms)``."""

    def __init__(self, scenario, plan: Optional["Plan"] = None, deviation: Optional[float] = None):
        self.scenario = load(scenario)
        plan_text = None if plan is None else plan.to_json()
        self._native = _coplan.NativeMonitor(self.scenario._native, plan_text, deviation)

    def report(self, t: float, observer: str, agent: str, position) -> list[dict]:
        """One sighting: at ``t`` seconds ``observer`` saw ``agent`` at ``position``."""
        return json.loads(
            self._native.report(float(t), observer, agent, [float(v) for v in position])
        )

    def finish(self, t: float) -> list[dict]:
        """The end of the sightings at ``t``: windows that ended unconfirmed."""
        return json.loads(self._native.finish(float(t)))

    @property
    def summary(self) -> tuple[int, int, int]:
        """``(confirmed, scheduled, alarms)`` so far."""
        return tuple(self._native.summary())


def _trajectory_lists(s: Scenario, trajectories) -> list:
    arr = np.asarray(trajectories, dtype=float)
    if arr.ndim != 3:
        raise InputError(
            f"trajectories: -: is an array of shape {arr.shape}, expected "
            f"(agents, steps + 1, dim) = ({len(s.agents)}, {s.steps + 1}, {s.dim})"
        )
    return arr.tolist()


def plan(
    scenario: Union[Scenario, PathLike, Mapping[str, Any]],
    *,
    formulation: Optional[Formulation] = None,
    reachability: Optional[bool] = None,
    time_limit: Optional[float] = None,
    max_iterations: Optional[int] = None,
    screening: Optional[float] = None,
    tol: Optional[float] = None,
    init: Union["Plan", np.ndarray, None] = None,
    progress: Optional[Callable[[dict], Any]] = None,
    decomposition: Optional[Decomposition] = None,
) -> Plan:
    """Plans the scenario as ``coplan plan`` does: the grid schedule planner when the scenario
    has no ``[[schedule]]``, the ADMM optimizer and its refinement, then the independent verifier.

    Keywords are ``coplan plan``'s options (None keeps the scenario's default):
    ``formulation`` ("focal" or "paper"), ``reachability`` (False: ``--no-reachability``),
    ``time_limit`` (seconds), ``max_iterations``, ``screening`` (metres, ``float('inf')``: all),
    ``tol`` (metres), ``init`` (a :class:`Plan` or an ``(agents, steps + 1, dim)`` array to
    re-plan from: ``--init``), ``decomposition`` ("auto", "coupled" or "per_agent":
    ``--decomposition``). ``progress`` is called every 10 iterations with a dict
    (``phase``, ``iteration``, ``primal``, ``dual``, ``violation``, ``objective``).

    An insecure result is returned, not raised: look at :attr:`Plan.verdict` and
    ``plan.solver["diagnosis"]``.
    """
    s = load(scenario)
    if isinstance(init, Plan):
        init = init.trajectories
    init_lists = None if init is None else _trajectory_lists(s, init)
    plan_text, report_text, schedule_text, step = _interruptible(
        lambda stop: _coplan.plan(
            s._native,
            reachability=reachability,
            formulation=formulation,
            time_limit=time_limit,
            max_iterations=max_iterations,
            screening=screening,
            tol=tol,
            init=init_lists,
            progress=progress,
            stop=stop,
            decomposition=decomposition,
        )
    )
    return Plan(
        scenario=s,
        data=json.loads(plan_text),
        report=Report(json.loads(report_text)),
        schedule=None if schedule_text is None else json.loads(schedule_text),
        schedule_step=step,
    )


def verify(
    scenario: Union[Scenario, PathLike, Mapping[str, Any]],
    trajectories: Union[Plan, np.ndarray, Sequence, PathLike],
    *,
    tol: float = 1e-4,
    strict: bool = False,
) -> Report:
    """Audits trajectories against the scenario alone, as ``coplan verify`` does: every
    constraint, the observations the trajectories realize (derived, never taken from a plan's
    claims) and every reachability interval in three attacker models.

    ``trajectories`` is an ``(agents, steps + 1, dim)`` array in scenario order, a
    :class:`Plan`, or the path of a plan file (coplan's or another planner's). ``strict`` also
    requires security when an observation only proves the agent within the observer's radius.
    """
    s = load(scenario)
    if isinstance(trajectories, Plan):
        trajectories = trajectories.trajectories
    if isinstance(trajectories, (str, os.PathLike)):
        path = os.fspath(trajectories)
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise InputError(f"{path}: -: cannot read the file: {e}") from None
        body = _coplan.verify_plan_text(s._native, text, path, tol=tol, strict=strict)
    else:
        lists = _trajectory_lists(s, trajectories)
        body = _coplan.verify_trajectories(s._native, lists, tol=tol, strict=strict)
    return Report(json.loads(body))


@dataclass
class Schedule:
    """The grid co-observation planner's result (``coplan schedule``).

    ``found`` says whether a secure schedule exists on the grid; then ``data`` is the schedule
    file (``coplan-schedule/1``) and ``trajectories`` its grid paths. Otherwise ``data`` gives
    the arrival ticks proven infeasible and the agents that cannot be secured.
    """

    scenario: Scenario
    found: bool
    data: dict

    @property
    def trajectories(self) -> Optional[np.ndarray]:
        """The grid paths, ``(agents, steps + 1, dim)``, when a schedule was found."""
        if not self.found:
            return None
        return np.array([a["trajectory"] for a in self.data["agents"]], dtype=float)

    @property
    def co_observations(self) -> list:
        """The planned mutual observations (``agents``, ``window`` in seconds): the scenario's
        ``[[schedule]]`` entries, when a schedule was found."""
        return self.data.get("schedule", []) if self.found else []

    @property
    def sensor_observations(self) -> list:
        """The planned static-sensor observations (``agent``, ``by``, ``step``)."""
        return self.data.get("sensor_observations", []) if self.found else []


def schedule(
    scenario: Union[Scenario, PathLike, Mapping[str, Any]],
    *,
    suggest_sensors: bool = False,
    time_limit: Optional[float] = None,
) -> Schedule:
    """Runs the grid co-observation schedule planner on the scenario (its own
    ``[[schedule]]``, if any, is not used, as with ``coplan schedule``).

    ``time_limit`` (seconds) stops the search without an answer: then ``found`` is False and
    ``data["stopped"]`` is True (no proof that none exists)."""
    s = load(scenario)
    kind, body = _coplan.schedule(
        s._native, suggest_sensors=suggest_sensors, time_limit=time_limit
    )
    data = json.loads(body)
    if kind == "stopped":
        data["stopped"] = True
    return Schedule(scenario=s, found=kind == "found", data=data)


def _plan_one(scenario: Scenario, settings: dict) -> Plan:
    return plan(scenario, **settings)


def plan_many(
    scenarios: Iterable[Union[Scenario, PathLike, Mapping[str, Any]]],
    *,
    ray: Optional[bool] = None,
    workers: Optional[int] = None,
    **settings,
) -> list[Plan]:
    """Plans many scenarios (a parameter sweep, a Monte Carlo study); returns the plans in the
    order given. Keywords are :func:`plan`'s.

    ``ray``: True runs every scenario as a Ray task (``ray.init()`` is called when Ray is not
    running yet: a local instance, or the cluster ``RAY_ADDRESS`` names); None uses Ray when it
    is installed and already initialized; False never does. Without Ray the scenarios run on a
    local thread pool of ``workers`` threads (default 1: each solve already uses every core).
    """
    items = [load(s) for s in scenarios]
    if "progress" in settings:
        raise TypeError("plan_many takes no progress callback (the solves run elsewhere)")
    if _use_ray(ray):
        import ray as ray_module

        if not ray_module.is_initialized():
            ray_module.init()
        remote = ray_module.remote(_plan_one)
        return ray_module.get([remote.remote(s, settings) for s in items])
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=max(1, workers or 1)) as pool:
        return list(pool.map(lambda s: _plan_one(s, settings), items))


def _use_ray(ray: Optional[bool]) -> bool:
    if ray is False:
        return False
    try:
        import ray as ray_module
    except ImportError:
        if ray:
            raise ImportError("plan_many(ray=True) needs Ray: pip install 'coplan[ray]'") from None
        return False
    return bool(ray) or ray_module.is_initialized()
