"""Benchmark: time per resolver step on the paper's arm, against pink's ``solve_ik`` in the same run.

    .venv/bin/python bench/bench_resolvers.py                       # everything, ~1 min
    .venv/bin/python bench/bench_resolvers.py --calls 2000 --rounds 5 --json out.json

A *step* is what the service and the simulator do per request / per tick: the generalized Jacobian
J* at a state (``model.generalized_jacobian``) and then ``resolve()`` with one resolver. Rows:

* ``J*``: the generalized Jacobian alone (crba + frame Jacobian + base solve, eq. 4);
* ``J* + pinv``, ``J* + gpm`` (eq. 11; ``gpm-sun`` / ``gpm-constant`` for the A/B factors);
* ``J* + qp[<backend>]`` for every backend of :mod:`solvers.resolvers.qp` (when that package is
  importable), each with its fallbacks disabled so that the row times that backend alone;
* ``J* + qp[<backend>]`` use the default qp (the ``interval`` sign policy: the band-free
  intervals of ker J swept at every call); ``J* + qp[nullspace, keep signs]`` is the keep-signs qp
  (:meth:`QpParameters.keep_signs`) on the null-space backend, for comparison;
* ``J* + qp, period + limits (resolve)`` and ``(stepper)``: the default qp as a control loop runs
  it (the call period 0.1 s and the joint limits' box at the state), called directly and through
  the stepping object every route uses (:mod:`solvers.stepping`): their ratio is the stepper's cost;
* ``pink+<solver>``: the peer baseline, one differential-IK step of pink on the same 7 joints
  (fixed base at the paper's mount, pink cannot express the free-floating momentum constraint):
  ``Configuration.update(q)`` (forward kinematics and Jacobians) then ``solve_ik`` with one
  ``FrameTask`` on the end effector whose target is the pose one twist-step ahead, with pink's
  default configuration and velocity limits (joint limits +-2 pi, 1 rad/s), for daqp, osqp and
  proxqp through qpsolvers.

Method: the same ``--calls`` random states (joint angles, base attitude, twist and current joint
rates at ~10 v_s) for every row; every call is timed alone with ``perf_counter_ns``; rows are
interleaved in ``--rounds`` rounds (shuffled order) so that background load hits all rows alike;
the garbage collector is off while timing; ``--clock cpu`` times the thread's CPU time instead of
wall time, for a machine that other work keeps busy. Reported: median, p95, p99 (us) and the median ratio to
``pink+daqp`` measured in the same run, plus each row's share of non-``ok`` statuses (a fast row that
fails is not fast). The machine's load average is printed: compare numbers at the same load only.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import random
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import GpmParameters, Status, make_resolver, resolve  # noqa: E402
from solvers.limits import velocity_bounds  # noqa: E402
from solvers.robot import PAPER_STRIBECK_VELOCITY, dh_placement, paper_arm, rpy_matrix  # noqa: E402
from solvers.stepping import CommandStepper, StepSettings  # noqa: E402

BASELINE = "pink+daqp"


def random_states(model: FreeFloatingModel, count: int, seed: int):
    """``count`` (q_full, q, twist, dq_now) tuples at ~10 v_s, any base attitude."""
    rng = np.random.default_rng(seed)
    vs = PAPER_STRIBECK_VELOCITY
    states = []
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, model.dof)
        quat = rng.normal(size=4)
        q_full = model.configuration(q, rng.normal(size=3), quat / np.linalg.norm(quat))
        states.append((q_full, q, rng.normal(size=6) * 10 * vs, rng.normal(size=model.dof) * 10 * vs))
    return states


def paper_states(model: FreeFloatingModel, count: int, resolver_name: str = "qp"):
    """States met along the paper's manoeuvre (section 4, defaults of ``Scenario``): the
    simulator is run once with ``resolver_name`` and every resolve() call inside the window
    [t1, t2] is recorded as (q_full, q, twist, dq_now); cycled to ``count`` states."""
    from solvers import stepping
    from solvers.simulation import Scenario, simulate

    recorded, configurations = [], []
    inner_resolve = stepping.resolve
    inner_kinematics, inner_step_kinematics = model.kinematics, model.step_kinematics

    # The loop calls step_kinematics() per step (kinematics() once at the start): record both, so
    # every resolve() is paired with the configuration its J* came from.
    def kinematics(q_full):
        configurations.append(np.array(q_full, copy=True))
        return inner_kinematics(q_full)

    def step_kinematics(q_full):
        configurations.append(np.array(q_full, copy=True))
        return inner_step_kinematics(q_full)

    def recording(resolver, jacobian, twist, dq_now, stribeck_velocity, optimise=True, **options):
        if optimise:
            q_full = configurations[-1]
            recorded.append((q_full, q_full[7:].copy(), np.array(twist, copy=True), np.array(dq_now, copy=True)))
        return inner_resolve(resolver, jacobian, twist, dq_now, stribeck_velocity, optimise=optimise, **options)

    stepping.resolve, model.kinematics, model.step_kinematics = recording, kinematics, step_kinematics
    try:  # the Python loop and step (the compiled ones call no resolve() to record): the same states
        simulate(model, Scenario(), make_resolver(resolver_name), compiled=False)
    finally:
        stepping.resolve = inner_resolve
        del model.kinematics, model.step_kinematics  # back to the class attributes
    if not recorded:
        raise RuntimeError("the paper scenario made no optimised resolve() call")
    return [recorded[i % len(recorded)] for i in range(count)]


def resolvers() -> dict[str, object]:
    """Row name -> resolver (None: J* alone)."""
    rows: dict[str, object] = {
        "J*": None,
        "J* + pinv": make_resolver("pinv"),
        "J* + gpm": make_resolver("gpm"),
        "J* + gpm-sun": make_resolver("gpm", GpmParameters(factor="sun")),
    }
    try:
        from solvers.resolvers.qp import BACKEND_NAMES, QpParameters
    except ImportError as exc:
        print(f"[qp resolver not importable: {exc}; its rows are skipped]", file=sys.stderr)
        return rows
    for backend in BACKEND_NAMES:
        rows[f"J* + qp[{backend}]"] = make_resolver("qp", QpParameters(backend=backend, fallbacks=()))
    rows["J* + qp[nullspace, keep signs]"] = make_resolver("qp", QpParameters.keep_signs(fallbacks=()))
    rows[BOUNDED_QP] = make_resolver("qp")
    rows[STEPPER_QP] = make_resolver("qp")
    return rows


#: The default qp as a control loop runs it: resolve() with the period and the joint limits' box,
#: and the same call made by the stepping object (solvers.stepping), which adds its own bookkeeping.
BOUNDED_QP = "J* + qp, period + limits (resolve)"
STEPPER_QP = "J* + qp, period + limits (stepper)"
PERIOD = 0.1


def step_function(model: FreeFloatingModel, resolver, name: str = ""):
    vs = PAPER_STRIBECK_VELOCITY
    jacobian = model.generalized_jacobian
    if name == BOUNDED_QP:

        def bounded(state):
            bounds = velocity_bounds(model.limits, state[1], PERIOD)
            return resolve(resolver, jacobian(state[0]), state[2], state[3], vs, period=PERIOD, bounds=bounds).status

        return bounded
    if name == STEPPER_QP:
        stepper = CommandStepper(resolver, StepSettings(vs, model.limits, PERIOD), model.dof, history=False)

        def stepped(state):
            return stepper.step(jacobian(state[0]), state[2], state[1], state[3]).status

        return stepped
    if resolver is None:

        def jacobian_only(state):
            jacobian(state[0])

        return jacobian_only

    def step(state):
        return resolve(resolver, jacobian(state[0]), state[2], state[3], vs).status

    return step


def fixed_base_arm():
    """The paper's 7 joints as a fixed-base Pinocchio model (mount pose at the root), for pink."""
    import pinocchio as pin

    robot = paper_arm()
    model = pin.Model()
    parent = 0
    mount = pin.SE3(rpy_matrix(*robot.mount_rpy), np.asarray(robot.mount_position, dtype=float))
    for i, link in enumerate(robot.links):
        placement = pin.SE3(dh_placement(link.dh))
        if i == 0:
            placement = mount * placement
        joint = pin.JointModelRZ()
        parent = model.addJoint(parent, joint, placement, link.name)
        body = link.body
        model.appendBodyToJoint(parent, pin.Inertia(body.mass, np.array(body.com), np.array(body.inertia)), pin.SE3.Identity())
    model.lowerPositionLimit[:] = -2 * np.pi
    model.upperPositionLimit[:] = 2 * np.pi
    model.velocityLimit[:] = 1.0
    model.addFrame(pin.Frame("end_effector", parent, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


def pink_steps(solvers=("daqp", "osqp", "proxqp")) -> dict[str, object]:
    try:
        import pink
        import pinocchio as pin
        import qpsolvers
        from pink.tasks import FrameTask
    except ImportError as exc:
        print(f"[pink not importable: {exc}; no peer baseline]", file=sys.stderr)
        return {}
    model = fixed_base_arm()
    data = model.createData()
    dt = 1e-3
    configuration = pink.Configuration(model, data, np.zeros(model.nq))
    task = FrameTask("end_effector", position_cost=1.0, orientation_cost=1.0)
    rows = {}
    for solver in solvers:
        if solver not in qpsolvers.available_solvers:
            continue

        def step(state, solver=solver):
            configuration.update(state[1])
            pose = configuration.get_transform_frame_to_world("end_effector")
            # Target one twist-step ahead ([v; omega] in the world frame), as the resolvers track.
            target = pin.SE3(pin.exp3(state[2][3:] * dt) @ pose.rotation, pose.translation + state[2][:3] * dt)
            task.set_target(target)
            return pink.solve_ik(configuration, [task], dt, solver=solver)

        rows[f"pink+{solver}"] = step
    return rows


CLOCKS = {
    # wall time: what a caller waits for (includes preemption by other processes)
    "wall": time.perf_counter_ns,
    # this thread's CPU time: robust to other load on the machine (not to cache pollution)
    "cpu": time.thread_time_ns,
}


def time_rows(rows: dict, states, rounds: int, warmup: int, clock=time.perf_counter_ns) -> tuple[dict, dict]:
    samples = {name: [] for name in rows}
    statuses = {name: {} for name in rows}
    for name, fn in rows.items():
        for state in states[:warmup]:
            fn(state)
    print(f"[warm-up done: {len(rows)} rows x {warmup} calls]", file=sys.stderr, flush=True)
    # What one timing costs by itself (thread_time_ns is a system call: ~0.7 us), subtracted below.
    overhead = int(np.median([-(clock() - clock()) for _ in range(2000)]))
    order = list(rows)
    per_round = max(1, len(states) // rounds)
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for r in range(rounds):
            random.shuffle(order)
            chunk = states[r * per_round:(r + 1) * per_round]
            for name in order:
                fn, out, counts = rows[name], samples[name], statuses[name]
                for state in chunk:
                    start = clock()
                    result = fn(state)
                    out.append(clock() - start - overhead)
                    if isinstance(result, Status):
                        counts[str(result)] = counts.get(str(result), 0) + 1
            print(f"[round {r + 1}/{rounds} done]", file=sys.stderr, flush=True)
    finally:
        if gc_was_enabled:
            gc.enable()
    print(f"[clock overhead {overhead} ns per sample, subtracted]", file=sys.stderr, flush=True)
    return samples, statuses


def summarise(samples: dict, statuses: dict) -> list[dict]:
    baseline = np.median(samples[BASELINE]) if BASELINE in samples else None
    table = []
    for name, values in samples.items():
        us = np.asarray(values) * 1e-3
        counts = statuses[name]
        total = sum(counts.values())
        row = {
            "row": name,
            "median_us": float(np.median(us)),
            "p95_us": float(np.percentile(us, 95)),
            "p99_us": float(np.percentile(us, 99)),
            "calls": int(us.size),
            "ratio_to_pink_daqp": float(np.median(us) * 1e3 / baseline) if baseline else None,
            "not_ok": (1.0 - counts.get("ok", 0) / total) if total else None,
        }
        table.append(row)
    return table


def markdown(table: list[dict]) -> str:
    lines = [
        f"| step | median us | p95 us | p99 us | x {BASELINE} (median) | not ok |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in table:
        ratio = f"{row['ratio_to_pink_daqp']:.2f}" if row["ratio_to_pink_daqp"] is not None else "-"
        not_ok = f"{100 * row['not_ok']:.1f} %" if row["not_ok"] is not None else "-"
        lines.append(
            f"| {row['row']} | {row['median_us']:.1f} | {row['p95_us']:.1f} | {row['p99_us']:.1f} | {ratio} | {not_ok} |"
        )
    return "\n".join(lines)


def interleaved_medians(pieces: dict, rounds: int, calls: int, warmup: int = 200) -> dict[str, list[float]]:
    """Per-round median (us) of each zero-argument callable, ``calls`` timed calls per round,
    rounds in shuffled order, garbage collector off."""
    medians = {name: [] for name in pieces}
    for fn in pieces.values():
        for _ in range(warmup):
            fn()
    clock = time.perf_counter_ns
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(rounds):
            names = list(pieces)
            random.shuffle(names)
            for name in names:
                fn, samples = pieces[name], []
                for _ in range(calls):
                    start = clock()
                    fn()
                    samples.append(clock() - start)
                medians[name].append(float(np.median(samples)) * 1e-3)
    finally:
        if gc_was_enabled:
            gc.enable()
    return medians


def breakdown(model: FreeFloatingModel, rounds: int = 10, calls: int = 1000) -> list[tuple[str, float]]:
    """Where a J* + gpm (and qp) step goes, at the paper's initial pose: each piece timed alone, interleaved,
    min over rounds of the per-round median (us). Not additive to the microsecond (timer and call
    overheads), but it shows which piece to attack."""
    from solvers.linalg import pseudoinverse
    from solvers.resolvers import VelocityTask

    vs = PAPER_STRIBECK_VELOCITY
    q_full = model.configuration(np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0]))
    jac = model.generalized_jacobian(q_full)
    twist, dq_now = np.array([0.01, 0.0, 0.01, 0.0, 0.001, 0.002]), np.full(model.dof, 3 * vs)
    gpm, qp = make_resolver("gpm"), make_resolver("qp")
    task = VelocityTask(jac, twist, dq_now, vs)
    import pinocchio as pin

    from solvers import _native
    from solvers.linalg import MAX_DAMPING, SINGULAR_THRESHOLD

    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    data = model.data
    mass = pin.crba(model.model, data, q_full)
    frame_jacobian = pin.computeFrameJacobian(model.model, data, q_full, model.ee_frame_id, frame)
    pieces = {
        "crba + frame Jacobian (Pinocchio alone)": lambda: (
            pin.crba(model.model, data, q_full),
            pin.computeFrameJacobian(model.model, data, q_full, model.ee_frame_id, frame),
        ),
        "kernel generalized_jacobian alone (eq. 4 from M and [J_b | J_m])":
            lambda: _native.generalized_jacobian(mass, frame_jacobian),
        "J* (generalized_jacobian)": lambda: model.generalized_jacobian(q_full),
        "kernel minimum_norm alone (QR route: J^+ x_dot, sigma, kernel)":
            lambda: _native.minimum_norm(jac, twist, SINGULAR_THRESHOLD, MAX_DAMPING),
        "pseudoinverse() (SVD route, near singularities)": lambda: pseudoinverse(jac),
        "VelocityTask (minimum_norm + input checks)": lambda: VelocityTask(jac, twist, dq_now, vs),
        "GpmResolver.resolve(task)": lambda: gpm.resolve(task),
        "QpResolver.resolve(task) (fast lane)": lambda: qp.resolve(task),
        "resolve(gpm) (task + gpm + diagnostics)": lambda: resolve(gpm, jac, twist, dq_now, vs),
        "J* + resolve(gpm)": lambda: resolve(gpm, model.generalized_jacobian(q_full), twist, dq_now, vs),
        "J* + resolve(qp)": lambda: resolve(qp, model.generalized_jacobian(q_full), twist, dq_now, vs),
    }
    medians = interleaved_medians(pieces, rounds, calls)
    best = {name: min(values) for name, values in medians.items()}
    return list(best.items())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="timed calls per row (default 3000)")
    parser.add_argument("--rounds", type=int, default=6, help="interleaved rounds (default 6)")
    parser.add_argument("--warmup", type=int, default=300, help="untimed calls per row first")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--states", choices=("random", "paper"), default="random",
                        help="random: any configuration and attitude, twist and rates ~10 v_s (default); "
                             "paper: the states of the paper's manoeuvre under the qp resolver, window only")
    parser.add_argument("--json", type=Path, help="also write the table as JSON here")
    parser.add_argument("--no-pink", action="store_true", help="skip the pink baseline rows")
    parser.add_argument("--breakdown", action="store_true",
                        help="only time the pieces of one J* + gpm step (min of per-round medians)")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                        help="wall: perf_counter (default); cpu: thread CPU time, robust to a loaded machine")
    args = parser.parse_args(argv)
    if args.calls < args.rounds or args.calls <= 0:
        parser.error("--calls must be >= --rounds > 0")

    model = FreeFloatingModel()
    if args.breakdown:
        load = os.getloadavg()[0]
        print(f"J* + gpm step at the paper's initial pose, load average {load:.2f} on {os.cpu_count()} cores")
        print("| piece | us (min of round medians) |\n| --- | ---: |")
        for name, us in breakdown(model):
            print(f"| {name} | {us:.2f} |")
        return 0
    if args.states == "paper":
        states = paper_states(model, args.calls)
    else:
        states = random_states(model, args.calls, args.seed)
    rows = {name: step_function(model, resolver, name) for name, resolver in resolvers().items()}
    if not args.no_pink:
        rows.update(pink_steps())
    random.seed(args.seed)
    load_before = os.getloadavg()
    samples, statuses = time_rows(rows, states, args.rounds, min(args.warmup, len(states)), CLOCKS[args.clock])
    load_after = os.getloadavg()
    table = summarise(samples, statuses)
    print(f"paper arm, {len(states)} {args.states} states x {len(rows)} rows, {args.rounds} interleaved rounds, "
          f"{args.clock} clock; "
          f"load average {load_before[0]:.2f} -> {load_after[0]:.2f} on {os.cpu_count()} cores")
    print(markdown(table))
    by_name = {row["row"]: row for row in table}
    gpm = by_name.get("J* + gpm")
    if gpm:
        print(f"target J* + gpm <= 20 us median: {gpm['median_us']:.1f} us")
    qp_rows = [row for row in table if row["row"].startswith("J* + qp[") and row["ratio_to_pink_daqp"]]
    for row in qp_rows:
        print(f"target {row['row']} <= 0.35 x {BASELINE}: {row['ratio_to_pink_daqp']:.2f} x")
    if BOUNDED_QP in by_name and STEPPER_QP in by_name:
        ratio = by_name[STEPPER_QP]["median_us"] / by_name[BOUNDED_QP]["median_us"]
        print(f"target stepper <= 1.10 x the resolve it wraps: {ratio:.3f} x")
    if args.json:
        args.json.write_text(json.dumps(
            {"clock": args.clock, "load_average": [load_before, load_after], "rows": table}, indent=2
        ))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
