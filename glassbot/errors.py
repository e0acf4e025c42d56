"""The error hierarchy (after python-can): catch `DeviceError` to handle any device trouble.

Codecs raise `ProtocolError` subclasses for bytes that break the protocol; drivers raise
`DeviceTimeout` when an answer or the data stream does not come in time and `DeviceLost` when the
link is gone. Reconnecting, with capped backoff, is the daemon's job: a driver fails clearly and fast.
"""

from __future__ import annotations


class GlassbotError(Exception):
    """Base of every error glassbot raises on purpose."""


class DeviceError(GlassbotError):
    """Something is wrong with a device or the link to it."""


class DeviceTimeout(DeviceError, TimeoutError):
    """A reply, or the data stream, did not arrive within its timeout."""


class DeviceLost(DeviceError, ConnectionError):
    """The link closed, or the device went silent."""


class ProtocolError(DeviceError, ValueError):
    """Bytes that do not follow the protocol (a malformed telegram, a bad field)."""


class SetupError(GlassbotError):
    """The host is not as glassbot needs it to start (e.g. another daemon owns the control socket).

    The CLI reports it as ``error: …`` and exits 2, like a config error: the user must fix something.
    """
