"""The notes of an answer: why its status is not ``ok``, as a code a client can branch on.

Every note is ``{"code", "joints", "message"}`` on the wire (:class:`Note`): ``code`` one of
:data:`NOTE_CODES` (stable: a new kind of note gets a new code), ``joints`` the 0-based joints it is
about (empty when it is about the whole answer), ``message`` the same in words, with the numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

#: code -> what it means (docs/api.md lists them the same).
NOTE_CODES = {
    "outside_position_limits": "the state is outside the joint position limits: not solved from, zero command",
    "no_null_space": "the task leaves no null space: the resolver returned the pseudo-inverse solution",
    "resolver_error": "the resolver raised an error: zero command",
    "wrong_shape": "the resolver returned the wrong number of joint velocities: zero command",
    "non_finite": "the resolver produced non-finite joint velocities: zero command",
    "residual_overflow": "the task residual cannot be represented: joint velocities withheld",
    "near_singular": "J* is near-singular: the pseudo-inverse is damped and the task met only approximately",
    "joint_limit_scaled": "the command was scaled uniformly into the joint limits (the twist followed more slowly)",
    "joint_limit_stop": "no motion along the command is within the joint limits: zero command",
    "joint_limit_bound": "the joint limits hold the answer at a bound at these joints",
    "floor_beyond_limits": "the Stribeck floor lies beyond the joint limits at these joints: the limits win",
    "twist_scaled": "the twist is infeasible within the joint limits: followed more slowly, same direction",
    "floor_slack": "these joints are below the floor v_s (1 + margin): no answer keeps them out of the band",
    "slewing": "moving between band-free intervals at the bounded null-space acceleration: these joints are below the floor meanwhile",
    "following_plan": "following a plan (the preview's or the manoeuvre's): these joints are below the floor on the way",
    "task_relaxed": "the task is relaxed within qp.task_tolerance so that every joint clears the band",
    "task_returning": "returning to the exact task after a relaxation, at the bounded acceleration",
    "task_equality_relaxed": "the task equality is relaxed (near-singular J*): least-squares task error",
    "fallback": "a QP backend's answer was rejected; the next one answered",
    "all_backends_failed": "every QP backend failed: answered with the pseudo-inverse solution, floors not enforced",
    "per_joint_floors": "one Stribeck velocity per joint: solved in floor-scaled joint rates",
    "other": "a resolver's own note (message only)",
}


@dataclass(frozen=True, slots=True)
class Note:
    """One note of an answer (module docstring)."""

    code: str
    message: str
    joints: tuple[int, ...] = ()

    @classmethod
    def of(cls, note: Note | str) -> Note:
        """``note`` as a :class:`Note` (a plain string is a resolver's own note, code ``other``)."""
        return note if isinstance(note, Note) else cls("other", str(note))

    def to_wire(self) -> dict:
        return {"code": self.code, "joints": list(self.joints), "message": self.message}
