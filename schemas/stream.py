"""The frames of WebSocket ``/v1/stream``: one connection is one sequence of commands.

Frames are JSON text. The client's first frame opens the session (:data:`StreamOpenChoice`: the
resolve request's fields without the state, and the resolver choice); the server answers
:class:`StreamOpened`. Every later client frame is one step (:class:`StreamStep`) or several
(:class:`StreamSteps`), each answered by exactly one frame, in order: :class:`StreamAnswer` (the
body ``/v1/resolve`` gives, plus the step's index ``k``), :class:`StreamAnswers` for several, or
:class:`StreamError`. A step that is invalid is answered with an error and does not count: ``k``
does not advance.
"""

from __future__ import annotations

from pydantic import Field, RootModel

from .common import WireModel
from .problems import Problem
from .resolve import ResolveResponse, StepSessionFields, StepStateFields
from .resolvers import choice_union

#: Most steps one frame may carry.
MAX_STEPS_PER_FRAME = 256
#: A plan id as POST /v1/plan answers it (32 hex digits), bounded generously.
PLAN_ID_LENGTH = 64


class StreamSessionFields(StepSessionFields):
    """The session's settings, and optionally the stored plan its steps follow."""

    plan: str | None = Field(
        None, min_length=1, max_length=PLAN_ID_LENGTH,
        description="A plan_id of POST /v1/plan: the session follows that plan step by step from the states sent "
        "(resolver 'qp', its sign_policy and max_acceleration the plan's; the robot and control_period must be the "
        "plan's). Step k of the session is the plan's step k. An unknown id: error frame, close 1008.",
    )


#: The opening frame: the settings of the session and its resolver choice, one variant per resolver.
StreamOpenChoice = choice_union(StreamSessionFields, "StreamOpen")


class StreamOpen(RootModel[StreamOpenChoice]):
    """The opening frame, discriminated on ``resolver``; ``.root`` is the variant."""


class StreamStep(StepStateFields):
    """One step: the state (joint vectors of the session's robot) and the commanded twist."""


class StreamSteps(WireModel):
    """Several steps in one frame, answered in order in one frame."""

    steps: list[StreamStep] = Field(min_length=1, max_length=MAX_STEPS_PER_FRAME,
                                    description=f"Steps, answered in order (at most {MAX_STEPS_PER_FRAME}).")


class OpenedSettings(StreamSessionFields):
    """What the session will use: every setting with its value (defaults filled in)."""

    resolver: str = Field(description="The resolver of the optimising steps.")
    parameters: dict | None = Field(description="Its parameter block, every field with its value (null: none).")
    stribeck_velocity: float | list[float] = Field(description="v_s used, rad/s (one per joint for per-joint floors).")
    idle_seconds: float = Field(description="The session closes (code 1001) when no frame arrives for this long.")


class StreamOpened(WireModel):
    opened: OpenedSettings


class StreamAnswer(ResolveResponse):
    k: int = Field(ge=0, description="0-based index of the step in this session.")


class StreamAnswers(WireModel):
    results: list[StreamAnswer] = Field(description="One answer per step of the frame, in order.")


class StreamError(WireModel):
    error: Problem = Field(description="What was wrong, naming the field (RFC 9457 problem details).")
