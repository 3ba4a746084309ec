"""HTTP checks of a running stribeck container, against maths computed here on the host.

Called by docker/test-deploy.sh once /healthz answers. Every resolver answer is checked against
quantities computed independently of the container: the generalized Jacobian J* (paper eq. 4)
from the host's copy of the robot model, and numpy's own SVD for the minimum-norm solution and
the null space. Nothing is compared with numbers the service reports about itself, except to
check that those reports agree with the independent ones.

The probe state is feasible by construction, so a correct QP *must* meet every floor:
  x_dot = J* (p + alpha n),  p = J*^+ x_small,  n spans ker J*,
with alpha such that 2 v_s <= |p_i + alpha n_i| <= half the joint speed limit for every joint. p alone (what pinv
returns) leaves joints inside the Stribeck band, so the floor check can tell qp from pinv.

Usage: STRIBECK_API_KEY=... python check_deployment.py BASE_URL     (exit 0: all checks passed)
The key the server was started with comes from the environment, not the command line.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
import urllib.error
import urllib.request

import numpy as np

from solvers.parameters.qp import QP_BACKENDS
from solvers.model import FreeFloatingModel

PAPER_Q0 = np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0])  # paper section 4.1
#: ||J* dq - x_dot|| bound, m/s and rad/s mixed (the answers are ~1e-16; this allows float noise).
TASK_RESIDUAL_TOL = 1e-9
#: Relative bound on |dq_i| >= v_s: the QP's tolerance is 1e-9 v_s, its floor sits at v_s (1 + 1 %).
FLOOR_TOL = 1e-6
HTTP_TIMEOUT_S = 30.0


class Checks:
    """Counts passes and failures and prints one line per check."""

    def __init__(self) -> None:
        self.failed: list[str] = []
        self.passed = 0

    def check(self, name: str, condition: bool, detail: str = "") -> bool:
        if condition:
            self.passed += 1
            print(f"  PASS  {name}")
        else:
            self.failed.append(name)
            print(f"  FAIL  {name}  {detail}")
        return condition


def request(base_url: str, method: str, path: str, body: dict | None = None,
            headers: dict[str, str] | None = None) -> tuple[int, dict | None]:
    """(HTTP status, JSON body or None); HTTP errors are returned, not raised."""
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base_url + path, data=data, method=method, headers=dict(headers or {}))
    if data is not None:
        req.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=HTTP_TIMEOUT_S) as response:
            status, raw = response.status, response.read()
    except urllib.error.HTTPError as error:
        status, raw = error.code, error.read()
    try:
        return status, json.loads(raw) if raw else None
    except json.JSONDecodeError:
        return status, {"raw": raw[:500].decode(errors="replace")}


#: Joint angles of the probe, rad: near the paper's theta_ini, at a state where a band-free theta_dot
#: exists within the paper arm's 10 deg/s joint speed limits (at theta_ini itself it does not: one
#: joint barely moves along ker J*, so lifting it above 2 v_s drives another past its limit).
PROBE_Q = np.array([-1.1011, -2.515, 2.5625, -0.5668, 2.2845, 2.9882, 0.3965])
#: The probe's joint speeds stay below this, rad/s: half the paper arm's 10 deg/s limit.
PROBE_SPEED = 0.5 * np.deg2rad(10.0)


def probe_state(model: FreeFloatingModel, stribeck_velocity: float):
    """(J*, twist, dq_feasible): a state where all floors can be met within the joint speed limits
    and pinv violates some.

    dq_feasible = p + alpha n is the middle of the alphas (a dense grid along ker J*) at which
    every 2 v_s <= |dq_i| <= PROBE_SPEED. It is also sent as the current velocity, so the QP's
    sign choice picks the sides of the floors on which the feasible point lies.
    """
    q_full = model.configuration(PROBE_Q, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
    jacobian = np.asarray(model.generalized_jacobian(q_full))
    _, _, vt = np.linalg.svd(jacobian)
    null_direction = vt[-1]                       # ker J* is one-dimensional for 7 joints, 6 task rows
    small_twist = np.array([0.002, -0.001, 0.0015, 0.0, 0.0, 0.0005])
    particular = np.linalg.pinv(jacobian) @ small_twist
    alphas = np.linspace(-1.0, 1.0, 200001)
    speeds = np.abs(particular[None, :] + alphas[:, None] * null_direction[None, :])
    feasible = alphas[np.all((speeds >= 2.0 * stribeck_velocity) & (speeds <= PROBE_SPEED), axis=1)]
    alpha = float(np.median(feasible)) if feasible.size else 0.0
    dq_feasible = particular + alpha * null_direction
    twist = jacobian @ dq_feasible
    return jacobian, twist, dq_feasible


def check_resolvers(checks: Checks, base_url: str, auth: dict[str, str]) -> None:
    model = FreeFloatingModel()
    stribeck_velocity = float(model.robot.stribeck_velocity)
    jacobian, twist, dq_now = probe_state(model, stribeck_velocity)
    pinv_dq = np.linalg.pinv(jacobian) @ twist
    null_direction = np.linalg.svd(jacobian)[2][-1]
    # Preconditions of the probe itself (host maths only): without them the floor check proves nothing.
    checks.check("probe: a task-exact point with every 2 v_s <= |dq_i| <= half the speed limit exists",
                 bool(np.abs(dq_now).min() >= 2 * stribeck_velocity * (1 - 1e-12)
                      and np.abs(dq_now).max() <= PROBE_SPEED)
                 and float(np.linalg.norm(jacobian @ dq_now - twist)) <= TASK_RESIDUAL_TOL)
    checks.check("probe: the minimum-norm answer leaves a joint inside the band",
                 bool(np.abs(pinv_dq).min() < stribeck_velocity))

    for resolver in ("pinv", "gpm", "qp"):
        body = {"resolver": resolver, "q": PROBE_Q.tolist(), "dq": dq_now.tolist(),
                "twist": twist.tolist(), "stribeck_velocity": stribeck_velocity}
        status, answer = request(base_url, "POST", "/v1/resolve", body, auth)
        if not checks.check(f"/v1/resolve {resolver}: 200", status == 200, f"got {status}: {answer}"):
            continue
        dq = np.asarray(answer["dq"], dtype=float)
        residual = float(np.linalg.norm(jacobian @ dq - twist))
        checks.check(f"/v1/resolve {resolver}: status ok", answer["status"] == "ok", f"got {answer['status']}: "
                     f"{answer['diagnostics'].get('notes')}")
        checks.check(f"/v1/resolve {resolver}: ||J* dq - x_dot|| = {residual:.1e} <= {TASK_RESIDUAL_TOL:g}",
                     dq.shape == (7,) and residual <= TASK_RESIDUAL_TOL, f"dq={dq.tolist()}")
        reported = float(answer["diagnostics"]["task_residual"])
        checks.check(f"/v1/resolve {resolver}: reported task_residual agrees",
                     abs(reported - residual) <= TASK_RESIDUAL_TOL, f"reported {reported:.3e}, host {residual:.3e}")
        if resolver == "pinv":
            checks.check("/v1/resolve pinv: minimum-norm (dq = numpy pinv(J*) x_dot, no null-space part)",
                         np.allclose(dq, pinv_dq, atol=1e-9) and abs(null_direction @ dq) <= 1e-9,
                         f"dq={dq.tolist()} expected={pinv_dq.tolist()}")
        if resolver == "qp":
            floor = stribeck_velocity * (1 - FLOOR_TOL)
            checks.check(f"/v1/resolve qp: every |dq_i| >= v_s (min |dq_i| / v_s = "
                         f"{np.abs(dq).min() / stribeck_velocity:.4f})",
                         bool(np.all(np.abs(dq) >= floor)), f"dq={dq.tolist()}")

    # Every QP backend is a compiled library of its own (the image strips their symbol tables).
    for backend in QP_BACKENDS:
        body = {"resolver": "qp", "q": PROBE_Q.tolist(), "dq": dq_now.tolist(), "twist": twist.tolist(),
                "stribeck_velocity": stribeck_velocity, "qp": {"backend": backend}}
        status, answer = request(base_url, "POST", "/v1/resolve", body, auth)
        ran = status == 200 and answer["diagnostics"]["qp"]["backend"] == backend
        residual = float(np.linalg.norm(jacobian @ np.asarray(answer["dq"]) - twist)) if ran else float("nan")
        checks.check(f"/v1/resolve qp backend {backend}: ran it, ||J* dq - x_dot|| = {residual:.1e}",
                     ran and residual <= TASK_RESIDUAL_TOL, f"got {status}: {answer}")


def check_simulate(checks: Checks, base_url: str, auth: dict[str, str]) -> None:
    """A 2 s run; its samples must conserve zero momentum (eq. 3) under the host's mass matrix."""
    duration, period = 2.0, 0.1
    body = {"resolver": "gpm", "duration": duration, "control_period": period, "window": [0.5, 1.5]}
    status, answer = request(base_url, "POST", "/v1/simulate", body, auth)
    if not checks.check("/v1/simulate (2 s, gpm): 200", status == 200, f"got {status}: {str(answer)[:400]}"):
        return
    series = answer["series"]
    t = np.asarray(series["t"], dtype=float)
    checks.check(f"/v1/simulate: samples from 0 to {duration} s ({len(t)} rows)",
                 len(t) >= 2 and t[0] == 0.0 and abs(t[-1] - duration) <= 1e-9 and bool(np.all(np.diff(t) > 0)),
                 f"t={t.tolist()}")
    checks.check("/v1/simulate: no failed resolver step", "failed" not in series["status"],
                 f"statuses={answer['summary'].get('statuses')}")
    model = FreeFloatingModel()
    worst = 0.0
    for q, dq, v_base, position, orientation in zip(series["q"], series["dq"], series["base_velocity"],
                                                    series["base_position"], series["base_orientation"]):
        q_full = model.configuration(np.asarray(q), np.asarray(position), np.asarray(orientation))
        mass = np.asarray(model.kinematics(q_full).mass_matrix)
        velocity = np.concatenate([v_base, dq])
        momentum = mass[:6] @ velocity                      # [linear; angular] momentum, base frame
        scale = np.linalg.norm(mass[:6, 6:] @ np.asarray(dq)) + 1e-12
        worst = max(worst, float(np.linalg.norm(momentum)) / scale)
    checks.check(f"/v1/simulate: zero momentum (eq. 3) at every sample (worst relative {worst:.1e} <= 1e-9)",
                 worst <= 1e-9)


def check_runtime_only(checks: Checks, base_url: str, auth: dict[str, str]) -> None:
    """The image holds the runtime without the optional extras: a PNG figure is a 501 problem naming
    the plots extra, while CSV, the OpenAPI document and the dashboard are served."""
    body = {"resolver": "pinv", "duration": 1.0, "control_period": 0.1}
    status, answer = request(base_url, "POST", "/v1/simulate?format=png", body, auth)
    checks.check("/v1/simulate?format=png: 501 naming stribeck[plots] (no matplotlib in the image)",
                 status == 501 and "stribeck[plots]" in (answer or {}).get("detail", ""), f"got {status}: {answer}")
    status, answer = request(base_url, "POST", "/v1/simulate?format=csv", body, auth)
    checks.check("/v1/simulate?format=csv: 200 (needs no extra)", status == 200 and answer["raw"].startswith("t_s,"),
                 f"got {status}: {answer}")
    for page in ("/openapi.json", "/ui"):
        status, _ = request(base_url, "GET", page, headers=auth)
        checks.check(f"{page}: 200", status == 200, f"got {status}")


def check_api_key(checks: Checks, base_url: str, api_key: str) -> None:
    body = {"resolver": "pinv", "q": PAPER_Q0.tolist(), "dq": [0.0] * 7, "twist": [0.01, 0, 0, 0, 0, 0]}
    status, _ = request(base_url, "POST", "/v1/resolve", body)
    checks.check("API key: no key -> 401", status == 401, f"got {status}")
    status, _ = request(base_url, "POST", "/v1/resolve", body, {"Authorization": "Bearer wrong-" + api_key})
    checks.check("API key: wrong bearer key -> 401", status == 401, f"got {status}")
    status, _ = request(base_url, "POST", "/v1/resolve", body, {"Authorization": f"Bearer {api_key}"})
    checks.check("API key: Authorization: Bearer -> 200", status == 200, f"got {status}")
    status, _ = request(base_url, "POST", "/v1/resolve", body, {"X-API-Key": api_key})
    checks.check("API key: X-API-Key -> 200", status == 200, f"got {status}")


def check_offline_docs(checks: Checks, base_url: str) -> None:
    """/docs and /redoc, and every script, style sheet and icon they reference, come from the image."""
    for page in ("/docs", "/redoc"):
        with urllib.request.urlopen(base_url + page, timeout=HTTP_TIMEOUT_S) as response:
            html = response.read().decode()
        references = re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", html)
        checks.check(f"{page}: references local assets only", bool(references) and all(r.startswith("/") for r in references),
                     f"got {references}")
        for reference in references:
            try:
                with urllib.request.urlopen(base_url + reference, timeout=HTTP_TIMEOUT_S) as response:
                    size = len(response.read())
                checks.check(f"{page}: {reference} served ({size} bytes)", size > 1000, "too small")
            except urllib.error.HTTPError as error:
                checks.check(f"{page}: {reference} served", False, f"got {error.code}")


def main(base_url: str, api_key: str) -> int:
    checks = Checks()
    auth = {"Authorization": f"Bearer {api_key}"}
    status, _ = request(base_url, "GET", "/healthz")
    checks.check("/healthz: 200", status == 200, f"got {status}")
    status, answer = request(base_url, "GET", "/readyz")
    checks.check("/readyz: 200", status == 200, f"got {status}: {answer}")
    check_api_key(checks, base_url, api_key)
    check_offline_docs(checks, base_url)
    check_runtime_only(checks, base_url, auth)
    check_resolvers(checks, base_url, auth)
    started = time.monotonic()
    check_simulate(checks, base_url, auth)
    print(f"  (simulate took {time.monotonic() - started:.2f} s)")
    print(f"HTTP checks: {checks.passed} passed, {len(checks.failed)} failed")
    return 1 if checks.failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1].rstrip("/"), os.environ["STRIBECK_API_KEY"]))
