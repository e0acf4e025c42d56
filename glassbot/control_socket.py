"""Taking the control socket's path, and giving it back, without harming anyone else's.

At start: a lock file beside the socket (`control.sock.lock`, flock) makes two starting daemons take
turns; then whatever is at the path is looked at, never blindly removed. Nothing there: bind. A socket
nobody answers on (a crashed daemon's): removed, then bind. A socket a daemon answers on, or anything
that is not a socket (a file someone put there): `SocketInUse`, and the daemon does not start.
At stop: the path is unlinked only if it still is the socket this daemon bound (same device and
inode); the lock file stays (removing a lock file lets two processes lock two different files).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import stat
from dataclasses import dataclass
from pathlib import Path

from glassbot import log
from glassbot.errors import SetupError

_log = log.get_logger(__name__)

PROBE_TIMEOUT_S = 1.0
BACKLOG = 128


class SocketInUse(SetupError):
    """The control socket's path belongs to a running daemon, or to something that is not a socket."""


def default_socket_path() -> Path:
    runtime = os.environ.get("RUNTIME_DIRECTORY")
    # systemd may pass several directories separated by ':'; ours is the first.
    base = Path(runtime.split(":")[0]) if runtime else Path("/run/glassbot")
    return base / "control.sock"


@dataclass
class ClaimedSocket:
    path: Path
    sock: socket.socket  # listening, non-blocking
    identity: tuple[int, int]  # (st_dev, st_ino) of the socket file we bound
    lock_fd: int

    def release(self) -> None:
        self.sock.close()
        with contextlib.suppress(FileNotFoundError):
            st = os.lstat(self.path)
            if (st.st_dev, st.st_ino) == self.identity:
                os.unlink(self.path)
            else:
                _log.warning(
                    "the control socket path was taken over meanwhile; leaving it", path=str(self.path)
                )
        os.close(self.lock_fd)  # releases the flock


def claim(path: Path, mode: int) -> ClaimedSocket:
    path.parent.mkdir(parents=True, exist_ok=True)
    lock_path = path.with_name(path.name + ".lock")
    lock_fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
    try:
        try:
            fcntl.flock(lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SocketInUse(
                f"another glassbot daemon is running with the control socket {path} "
                f"(it holds {lock_path}); stop it first, or give this one another --socket"
            ) from None
        _clear_stale(path)
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.bind(str(path))
            os.chmod(path, mode)
            st = os.lstat(path)
            sock.listen(BACKLOG)
            sock.setblocking(False)
        except BaseException:
            sock.close()
            raise
    except BaseException:
        os.close(lock_fd)
        raise
    return ClaimedSocket(path, sock, (st.st_dev, st.st_ino), lock_fd)


def _clear_stale(path: Path) -> None:
    """Remove a socket nobody answers on; refuse anything else that is at `path`."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if not stat.S_ISSOCK(st.st_mode):
        raise SocketInUse(
            f"{path} exists and is not a socket; not removing it (move it, or choose another --socket)"
        )
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(PROBE_TIMEOUT_S)
    try:
        probe.connect(str(path))
    except ConnectionRefusedError:
        _log.info("removing a stale control socket (nobody answers on it)", path=str(path))
        os.unlink(path)
        return
    except OSError as err:  # a full backlog (timeout), no permission…: someone is there, or may be
        raise SocketInUse(
            f"cannot tell whether a daemon is listening on {path} ({err}); not removing it"
        ) from None
    finally:
        probe.close()
    raise SocketInUse(
        f"a glassbot daemon is already listening on {path}; stop it first, or give this one another --socket"
    )
