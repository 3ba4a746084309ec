"""WebSocket /v1/stream: a streaming session of commands for live loops (:mod:`service.streams`)."""

from __future__ import annotations

from fastapi import APIRouter, WebSocket

from ..connections import CURRENT_CONNECTION
from ..streams import serve_stream

router = APIRouter(tags=["stream"])


@router.websocket("/v1/stream", name="stream_commands")
async def stream_commands(websocket: WebSocket) -> None:
    """One session: an opening frame, then one answer per step frame (docs/api.md)."""
    await serve_stream(websocket, CURRENT_CONNECTION.get())
