"""JSON-RPC 2.0 over newline-delimited JSON, sans-IO: bytes of one line in, a `Call` or an `RpcError` out.

A request is ``{"jsonrpc": "2.0", "id": 1, "method": "status", "params": {…}}``; its reply is
``{"jsonrpc": "2.0", "id": 1, "result": …}`` or ``{"jsonrpc": "2.0", "id": 1, "error": {"code": …,
"message": …}}``. A request without ``id`` is a notification: it is carried out and never answered.
Params are by name (an object) or absent; by position (an array) is refused with -32602.

Choices where the specification leaves room:
- Requests without ``"jsonrpc"`` are accepted (DESIGN.md's original contract, ``{"id", "method",
  "params"}``, is a subset of 2.0 and clients written to it keep working); any other value than
  ``"2.0"`` is an invalid request. Replies always carry ``"jsonrpc": "2.0"``.
- Batches (a JSON array) are not supported: they are answered with one -32600 error, id null.
- A line longer than the server's limit, or nested deeper than `MAX_DEPTH`, is not parsed at all
  (-32600 and -32700): no request of ours needs more than two levels, and a parser walking
  thousands of levels runs out of stack.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from itertools import accumulate
from typing import Any

import msgspec

from glassbot.errors import GlassbotError

VERSION = "2.0"

PARSE_ERROR = -32700
INVALID_REQUEST = -32600
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603
# Application errors (-32000..-32099): the request was understood and refused.
REFUSED = -32000
# Sent, id null, to a connection the server closes: it was idle too long, or made room for a new one.
CLOSING = -32001

MAX_DEPTH = 32

RequestId = int | str | None


class RpcError(GlassbotError):
    """An error reply: `code` and `message`, and the id of the request when it is known."""

    def __init__(self, code: int, message: str, req_id: RequestId = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.req_id = req_id


@dataclass(frozen=True, slots=True)
class Call:
    method: str
    params: dict[str, Any]
    id: RequestId
    notification: bool  # no "id": carry it out, answer nothing


# A JSON string; one that never ends runs to the end of the line (so that a failed match never
# makes the engine retry from every later quote: quadratic on a line of escaped quotes).
_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*(?:"|\\?\Z)', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")
_STEP = [0] * 256
for _b in b"[{":
    _STEP[_b] = 1
for _b in b"]}":
    _STEP[_b] = -1


def too_deep(line: bytes, limit: int = MAX_DEPTH) -> bool:
    """Whether arrays and objects nest deeper than `limit` in a JSON text (brackets in strings do not
    count). For invalid JSON it may answer True where a parser would have failed first, never False
    where a parser would go deeper."""
    brackets = _STRING.sub(b"", line).translate(None, _NOT_BRACKETS)
    if len(brackets) <= limit:  # every request of ours
        return False
    return any(depth > limit for depth in accumulate(map(_STEP.__getitem__, brackets)))


def parse(line: bytes) -> Call:
    """One request line (without or with its newline) as a `Call`; `RpcError` says what is wrong."""
    if too_deep(line):
        raise RpcError(PARSE_ERROR, f"JSON nested deeper than {MAX_DEPTH} levels")
    try:
        obj = msgspec.json.decode(line)
    except (msgspec.DecodeError, RecursionError) as err:
        raise RpcError(PARSE_ERROR, f"not JSON: {err}") from None
    if isinstance(obj, list):
        raise RpcError(INVALID_REQUEST, "batch requests are not supported: send one request per line")
    if not isinstance(obj, dict):
        raise RpcError(INVALID_REQUEST, f"a request is a JSON object, got {type(obj).__name__}")
    has_id = "id" in obj
    req_id = obj.get("id")
    if isinstance(req_id, bool) or not isinstance(req_id, int | str | None):
        raise RpcError(INVALID_REQUEST, "id must be a string, an integer or null")
    version = obj.get("jsonrpc", VERSION)
    if version != VERSION:
        raise RpcError(INVALID_REQUEST, f'"jsonrpc" must be "2.0", got {version!r}', req_id)
    unknown = sorted(set(obj) - {"jsonrpc", "id", "method", "params"})
    if unknown:
        raise RpcError(INVALID_REQUEST, f"unknown member(s) {', '.join(unknown)}", req_id)
    method = obj.get("method")
    if not isinstance(method, str):
        raise RpcError(INVALID_REQUEST, 'a request needs "method", a string', req_id)
    params = obj.get("params", {})
    if isinstance(params, list):
        raise RpcError(INVALID_PARAMS, "params are taken by name: send an object", req_id)
    if not isinstance(params, dict):
        raise RpcError(INVALID_REQUEST, "params must be an object", req_id)
    return Call(method, params, req_id, notification=not has_id)


def request(req_id: RequestId, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
    msg: dict[str, Any] = {"jsonrpc": VERSION, "id": req_id, "method": method}
    if params:
        msg["params"] = params
    return msg


def result(req_id: RequestId, value: Any) -> dict[str, Any]:
    return {"jsonrpc": VERSION, "id": req_id, "result": value}


def error(req_id: RequestId, code: int, message: str) -> dict[str, Any]:
    return {"jsonrpc": VERSION, "id": req_id, "error": {"code": code, "message": message}}


def notification(method: str, params: dict[str, Any]) -> dict[str, Any]:
    return {"jsonrpc": VERSION, "method": method, "params": params}


_encoder = msgspec.json.Encoder()


def encode_line(msg: Any) -> bytes:
    return _encoder.encode(msg) + b"\n"
