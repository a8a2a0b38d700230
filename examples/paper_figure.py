"""The paper's Fig. 2 from Python: plan `scenarios/paper.toml`, check it with the independent
verifier, and draw it with matplotlib (trajectories, co-observations, the reachability ellipses
between observations, the forbidden zones and the obstacle).

    pip install './python[plot]'
    python examples/paper_figure.py paper.png
"""

import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import coplan  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main(out: str) -> None:
    scenario = coplan.load(ROOT / "scenarios" / "paper.toml")
    plan = coplan.plan(scenario)
    report = coplan.verify(scenario, plan.trajectories)
    print(plan)
    print(report)
    if not report.secure:
        sys.exit(f"not secure: {report.failures or report.attacks_in('free')}")
    fig, ax = plt.subplots(figsize=(7, 6))
    plan.plot(ax)
    ax.set_title(
        f"{scenario.name}: {plan.verdict}, worst free-space margin {plan.margins['free']:.3f} m"
    )
    fig.savefig(out, dpi=120, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "paper.png")
