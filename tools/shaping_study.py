"""The anti-swing study in docs/shaping.md: its tables and figures, made from scratch.

    python tools/shaping_study.py [--out docs/img] [--controllers pole-placement,lqr,nmpc]
                                  [--part all|shapers|nmpc|per-axis|feedforward] [--shapings zvd,...]

Runs scenarios 1-3 and `square` with the step (no shaping), ZV, ZVD, EI, minimum-jerk and swing-free references
for each controller; then scenario 3 with the load 30 % lighter and heavier while the shapers stay
tuned to Table 1's load; and draws the shapers' sensitivity curves. Then the NMPC's preview, the
per-axis references on scenario 3 with LQR, and the linear controllers' feed-forward of the
reference's derivatives. Prints the markdown tables.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from uavrig import sim
from uavrig.params import Params
from uavrig.scenario import shaping
from uavrig.scenario.schema import Scenario, load_scenario, with_shaping

SHAPINGS = ("none", "zv", "zvd", "ei", "min-jerk", "swing-free")
SCENARIOS = ("scenario1", "scenario2", "scenario3", "square")


def _fmt(v: float | None, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _row(label: str, m: dict) -> str:
    t = m.get("target", m)  # against the unshaped target (the step's own metrics are against it already)
    st = t["settling_time"]
    return (f"| {label} | {_fmt(m['max_abs_phi'], 3)} | {_fmt(t['residual_swing'], 3)} | {_fmt(st['x'])} | "
            f"{_fmt(st['y'])} | {_fmt(m['peak_T'], 1)} |")


HEADER = ("| shaping | max abs phi [rad] | residual swing [rad] | settle x [s] | settle y [s] | peak T [N] |\n"
          "|---|---|---|---|---|---|")


def study(controllers: list[str], out: Path, shapings: tuple[str, ...] = SHAPINGS) -> None:
    """Print the tables, write the figures (only when every shaping is run: they show them all)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    omega, zeta = shaping.pendulum_mode(Params())
    print(f"Pendulum mode (Table 1, quadrotor held level): omega = {omega:.4f} rad/s, zeta = {zeta:.4f}\n")
    runs: dict[tuple[str, str, str], object] = {}
    for scen in SCENARIOS:
        base = load_scenario(scen)
        for ctrl in controllers:
            print(f"### {scen}, {ctrl}\n\n{HEADER}")
            for sh in shapings:
                sc = base if sh == "none" else with_shaping(base, sh)
                r = sim.run(sc, ctrl)
                runs[(scen, ctrl, sh)] = r
                print(_row("step" if sh == "none" else sh, r.metrics))
            print()
            sys.stdout.flush()

    # robustness: the load 30 % lighter / heavier, the shapers tuned to Table 1's load
    print("### Robustness: scenario 3, shapers tuned to Table 1's m1, the load changed\n")
    base = load_scenario("scenario3")
    for ctrl in controllers:
        print(f"#### {ctrl}\n\n| shaping | m1 x 0.7: max abs phi | residual swing | m1 x 1.3: max abs phi | "
              "residual swing |\n|---|---|---|---|---|")
        for sh in shapings:
            cells = []
            for f in (0.7, 1.3):
                raw = {**base.raw, "params": {"m1": Params().m1 * f}, "name": f"scenario3-m1x{f}"}
                sc = Scenario.from_dict(raw, source="scenario3, load changed")
                if sh in ("zv", "zvd", "ei"):
                    sc = with_shaping(sc, {"type": sh, "omega": omega, "zeta": zeta})
                elif sh == "swing-free":
                    sc = with_shaping(sc, {"type": sh, "omega": omega, "zeta": zeta})
                elif sh == "min-jerk":
                    sc = with_shaping(sc, sh)
                m = sim.run(sc, ctrl).metrics
                t = m.get("target", m)
                cells += [_fmt(m["max_abs_phi"], 3), _fmt(t["residual_swing"], 3)]
            print(f"| {'step' if sh == 'none' else sh} | " + " | ".join(cells) + " |")
        print()

    if tuple(shapings) != SHAPINGS:
        print("(a subset of the shapings: the figures, which show them all, are not redrawn)")
        return
    out.mkdir(parents=True, exist_ok=True)
    # sensitivity curves
    fig, ax = plt.subplots(figsize=(7, 4))
    ratio = np.linspace(0.4, 1.6, 601)
    for name in ("zv", "zvd", "ei"):
        s = shaping.make_shaper(name, omega, zeta)
        ax.plot(ratio, 100 * s.residual(ratio * omega), label=f"{name.upper()} ({s.duration:.2f} s)")
    ax.axhline(5, color="grey", lw=0.8, ls=":", label="5 %")
    for f in (0.7, 1.3):  # where the load's mode moves for m1 x 0.7 / x 1.3
        w, _ = shaping.pendulum_mode(Params().with_overrides({"m1": Params().m1 * f}))
        ax.axvline(w / omega, color="k", lw=0.6, ls="--")
    ax.set_xlabel("mode frequency / design frequency  (dashed: the load 30 % lighter, heavier)")
    ax.set_ylabel("residual vibration [% of a step's]")
    ax.set_title(f"Shaper sensitivity, designed for omega = {omega:.2f} rad/s, zeta = {zeta:.3f}")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "shaping_sensitivity.png", dpi=110)
    plt.close(fig)
    # scenario 3 with each controller: x and phi over time for each shaping
    fig, axes = plt.subplots(2, len(controllers), figsize=(5 * len(controllers), 6), sharex=True, squeeze=False)
    for j, ctrl in enumerate(controllers):
        for sh in SHAPINGS:
            r = runs[("scenario3", ctrl, sh)]
            axes[0, j].plot(r.t_fine, r.x_fine[:, 0], label="step" if sh == "none" else sh)
            axes[1, j].plot(r.t_fine, r.x_fine[:, 3])
        axes[0, j].set_title(f"scenario 3, {ctrl}")
        axes[0, j].set_ylabel("x [m]")
        axes[1, j].set_ylabel("phi [rad]")
        axes[1, j].set_xlabel("t [s]")
    _finish(fig, axes, 12, out / "shaping_scenario3.png")
    print(f"figures: {out / 'shaping_sensitivity.png'}, {out / 'shaping_scenario3.png'}")


class HeldOverHorizon:
    """A reference that a predictive controller sees held constant over its horizon.

    Called with an array of times t + k Ts (what the NMPC does once per sample), it returns the
    reference at the first of them for all; called with one time, the reference there. The NMPC
    then plans as if the reference stayed where it is now: no preview of the shaped moves.
    """

    def __init__(self, reference: object) -> None:
        self.reference = reference

    def __getattr__(self, name: str) -> object:  # kind, target, shaper, ...: the run's meta describes the shaping
        return getattr(self.reference, name)

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """The reference at t, or at t[0] for every entry of an array t."""
        tt = np.asarray(t, dtype=float)
        if tt.ndim == 0:
            return self.reference(tt)
        return np.tile(np.asarray(self.reference(tt.ravel()[0]), dtype=float), (tt.size, 1)).reshape(*tt.shape, 2)


def held_nmpc() -> type:
    """The NMPC controller planning with the reference held over its horizon (:class:`HeldOverHorizon`)."""
    from uavrig.registry import load_controller_class

    nmpc = load_controller_class("nmpc")

    class HeldNMPC(nmpc):  # type: ignore[misc, valid-type]
        def reset(self, reference: object) -> None:
            super().reset(HeldOverHorizon(reference))

    return HeldNMPC


def nmpc_study() -> None:
    """What the NMPC's preview of the shaped reference buys, and a heavier swing weight in its cost."""
    base = load_scenario("scenario3")
    print("### The NMPC's preview (scenario 3, n30)\n")
    print("| reference | preview | max abs phi [rad] | residual swing [rad] | settle x [s] | settle y [s] | "
          "peak T [N] |\n|---|---|---|---|---|---|---|")
    for sh in ("none", "zvd", "min-jerk"):
        sc = base if sh == "none" else with_shaping(base, sh)
        for preview in (True, False):
            m = sim.run(sc, "nmpc" if preview else held_nmpc(), preset="n30").metrics
            t = m.get("target", m)
            print(f"| {'step' if sh == 'none' else sh} | {'yes' if preview else 'no (held)'} | "
                  f"{_fmt(m['max_abs_phi'], 3)} | {_fmt(t['residual_swing'], 3)} | {_fmt(t['settling_time']['x'])} | "
                  f"{_fmt(t['settling_time']['y'])} | {_fmt(m['peak_T'], 1)} |")
    print()
    print("### A heavier swing weight in the NMPC's cost (scenario 3, n30, step)\n")
    print("| Q (x, y, theta, phi, xd, yd, thetad, phid) | max abs phi [rad] | residual swing [rad] | settle x [s] | "
          "settle y [s] | peak T [N] |\n|---|---|---|---|---|---|")
    for Q in ([100, 100, 100, 100, 10, 10, 10, 10], [100, 100, 100, 1000, 10, 10, 10, 100]):
        m = sim.run(base, "nmpc", preset="n30", overrides={"Q": Q}).metrics
        print(f"| {Q} | {_fmt(m['max_abs_phi'], 3)} | {_fmt(m['residual_swing'], 3)} | "
              f"{_fmt(m['settling_time']['x'])} | {_fmt(m['settling_time']['y'])} | {_fmt(m['peak_T'], 1)} |")
    print()


#: Per-axis references tried for scenario 3 with LQR design2 (label, shaping, feedforward).
PER_AXIS: tuple[tuple[str, object, bool], ...] = (
    ("step", None, False),
    ("zvd (both axes)", "zvd", False),
    ("zvd on x, y a step", {"type": "zvd", "axes": ["x"]}, False),
    ("min-jerk (both axes, defaults)", "min-jerk", False),
    ("min-jerk (both axes, defaults)", "min-jerk", True),
    *((f"x zvd, y min-jerk thrust_margin {f}", {"x": "zvd", "y": {"type": "min-jerk", "v_max": 2.0,
                                                                  "thrust_margin": f}}, ff)
      for f in (0.4, 0.6, 0.8) for ff in (False, True)),
    *((f"x zvd, y min-jerk thrust_margin {f}", {"x": "zvd", "y": {"type": "min-jerk", "v_max": 2.0,
                                                                  "thrust_margin": f}}, True)
      for f in (0.5, 0.7)),
    ("x zv, y min-jerk thrust_margin 0.6", {"x": "zv", "y": {"type": "min-jerk", "v_max": 2.0,
                                                              "thrust_margin": 0.6}}, True),
    ("x ei, y min-jerk thrust_margin 0.6", {"x": "ei", "y": {"type": "min-jerk", "v_max": 2.0,
                                                              "thrust_margin": 0.6}}, True),
    ("x min-jerk, y min-jerk thrust_margin 0.6", {"x": "min-jerk", "y": {"type": "min-jerk", "v_max": 2.0,
                                                                         "thrust_margin": 0.6}}, True),
    ("swing-free (both axes, defaults)", "swing-free", False),
    ("swing-free (both axes, defaults)", "swing-free", True),
    *((f"x swing-free v_max {v}, y min-jerk thrust_margin 0.6",
       {"x": {"type": "swing-free", "v_max": v}, "y": {"type": "min-jerk", "v_max": 2.0, "thrust_margin": 0.6}}, ff)
      for v in (0.3, 0.4, 0.5) for ff in (False, True)),
)


def per_axis_study() -> None:
    """Scenario 3, LQR design2: which per-axis reference meets 'max |phi| <= 1/4 of the step's and x and y
    settle sooner than after the step'.
    """
    base = load_scenario("scenario3")
    step = sim.run(base, "lqr", preset="design2").metrics
    phi_lim = step["max_abs_phi"] / 4
    st0 = step["settling_time"]
    print(f"### Per-axis references (scenario 3, LQR design2; goal: max abs phi <= {phi_lim:.3f} rad, settle x < "
          f"{st0['x']:.2f} s, y < {st0['y']:.2f} s)\n")
    print("| reference | feedforward | max abs phi [rad] | residual swing [rad] | settle x [s] | settle y [s] | "
          "peak T [N] | saturated [%] | goal met |\n|---|---|---|---|---|---|---|---|---|")
    for label, sh, ff in PER_AXIS:
        sc = base if sh is None else with_shaping(base, sh)
        m = sim.run(sc, "lqr", preset="design2", overrides={"feedforward": True} if ff else None).metrics
        t = m.get("target", m)
        st = t["settling_time"]
        met = (m["max_abs_phi"] <= phi_lim and st["x"] is not None and st["x"] < st0["x"]
               and st["y"] is not None and st["y"] < st0["y"])
        print(f"| {label} | {'on' if ff else 'off'} | {_fmt(m['max_abs_phi'], 3)} | {_fmt(t['residual_swing'], 3)} | "
              f"{_fmt(st['x'])} | {_fmt(st['y'])} | {_fmt(m['peak_T'], 1)} | {100 * m['saturated_fraction']:.1f} | "
              f"{'yes' if met else 'no'} |")
        sys.stdout.flush()
    print()


#: References with derivatives for the feed-forward study (scenario, label, shaping).
FF_CASES: tuple[tuple[str, str, object], ...] = (
    ("scenario1", "min-jerk", "min-jerk"),
    ("scenario2", "min-jerk", "min-jerk"),
    ("scenario3", "min-jerk", "min-jerk"),
    ("scenario3", "min-jerk, a_max 2, v_max 1", {"type": "min-jerk", "v_max": 1.0, "a_max": 2.0}),
    ("scenario3", "swing-free", "swing-free"),
    ("square", "waypoint ramps", None),
    ("square", "min-jerk", "min-jerk"),
    ("square", "swing-free", "swing-free"),
)


def feedforward_study(out: Path) -> None:
    """The linear controllers with and without the reference's derivatives fed forward."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    print("### Feed-forward of the reference's derivatives (the linear controllers at their default presets)\n")
    print("| scenario | reference | controller | feedforward | max abs phi [rad] | residual swing [rad] | "
          "settle x [s] | settle y [s] | peak T [N] | max tracking error x, y [mm] |\n"
          "|---|---|---|---|---|---|---|---|---|---|")
    keep = {}
    for scen, label, sh in FF_CASES:
        base = load_scenario(scen)
        sc = base if sh is None else with_shaping(base, sh)
        for ctrl in ("pole-placement", "lqr"):
            for ff in (False, True):
                r = sim.run(sc, ctrl, overrides={"feedforward": ff})
                m = r.metrics
                t = m.get("target", m)
                st = t["settling_time"]
                err = 1e3 * np.abs(np.asarray(r.x_fine)[:, :2] - np.asarray(r.reference_fine)).max(axis=0)
                if r.meta["end_reason"] != "completed":
                    print(f"| {scen} | {label} | {ctrl} | {'on' if ff else 'off'} | {r.meta['end_reason']} "
                          "| | | | | |")
                    continue
                print(f"| {scen} | {label} | {ctrl} | {'on' if ff else 'off'} | {_fmt(m['max_abs_phi'], 3)} | "
                      f"{_fmt(t['residual_swing'], 3)} | {_fmt(st['x'])} | {_fmt(st['y'])} | {_fmt(m['peak_T'], 1)} | "
                      f"{err[0]:.0f}, {err[1]:.0f} |")
                sys.stdout.flush()
                if scen == "scenario3" and label == "min-jerk":
                    keep[(ctrl, ff)] = r
    print()
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True, squeeze=False)
    for j, ctrl in enumerate(("pole-placement", "lqr")):
        for ff in (False, True):
            r = keep[(ctrl, ff)]
            lab = f"feedforward {'on' if ff else 'off'}"
            axes[0, j].plot(r.t_fine, r.x_fine[:, 0], label=lab)
            axes[1, j].plot(r.t_fine, r.x_fine[:, 1], label=lab)
            axes[2, j].plot(r.t_fine, r.x_fine[:, 3], label=lab)
        axes[0, j].plot(r.t_fine, r.reference_fine[:, 0], "k:", lw=1, label="reference (min-jerk)")
        axes[1, j].plot(r.t_fine, r.reference_fine[:, 1], "k:", lw=1)
        axes[0, j].set_title(f"scenario 3, min-jerk, {ctrl}")
        axes[0, j].set_ylabel("x [m]")
        axes[1, j].set_ylabel("y [m]")
        axes[2, j].set_ylabel("phi [rad]")
        axes[2, j].set_xlabel("t [s]")
    _finish(fig, axes, 8, out / "shaping_feedforward.png")
    print(f"figure: {out / 'shaping_feedforward.png'}")



def _finish(fig, axes, t_max: float, path: Path) -> None:
    """Grid and time axis 0..t_max on every panel, the legend of the first, then save and close."""
    import matplotlib.pyplot as plt

    for a in axes.flat:
        a.grid(True, alpha=0.3)
        a.set_xlim(0, t_max)
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    """Parse the options and run the study."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/img"), help="folder for the figures")
    ap.add_argument("--controllers", default="pole-placement,lqr,nmpc", help="comma-separated controllers")
    ap.add_argument("--shapings", default=",".join(SHAPINGS),
                    help="comma-separated shapings of the shapers' study (all by default; a subset prints its "
                         "rows and draws no figure)")
    ap.add_argument("--part", choices=["all", "shapers", "nmpc", "per-axis", "feedforward"], default="all",
                    help="the shapers' study, the NMPC's (preview, swing weight), the per-axis references, the "
                         "linear controllers' feed-forward, or all of them (default)")
    args = ap.parse_args()
    if args.part in ("all", "shapers"):
        chosen = tuple(x for x in args.shapings.split(",") if x)
        unknown = sorted(set(chosen) - set(SHAPINGS))
        if unknown:
            ap.error(f"--shapings: unknown {unknown}; known: {', '.join(SHAPINGS)}")
        study([c for c in args.controllers.split(",") if c], args.out, chosen)
    if args.part in ("all", "nmpc"):
        nmpc_study()
    if args.part in ("all", "per-axis"):
        per_axis_study()
    if args.part in ("all", "feedforward"):
        feedforward_study(args.out)


if __name__ == "__main__":
    main()
