"""A Pioneer P3-DX at the byte level: ARCOS over a pty (and optionally TCP), driving a `SimRobot`.

It models the real robot rather than MobileSim where the two differ: it waits in the sync state,
echoes SYNC0/SYNC1 and answers SYNC2 with name, class and subclass; after OPEN the motors stay
disabled until ENABLE 1; a SIP goes out every SipCycle (100 ms), type 0x32 while the robot stands and
0x33 while it moves, with the odometry counters wrapping at 16 bits and the heading at ±2048; the
watchdog stops the robot after 2 s without a client packet and, like ARCOS, resumes the old setpoints
on the next packet (so clients must send STOP first after a gap). It uses the same codec as the
driver (`glassbot.drivers.arcos`).

Two layers: `P3dxFirmware` is the robot's firmware as a pure state machine (bytes and simulated time
in, bytes out), and `P3dxEmulator` connects it to a pty behind a stable symlink and to a TCP port,
stepping on a `SimClock` that a world simulation may share. The pty keeps a state across clients, as
a serial cable does: a client that leaves without CLOSE leaves the robot open. A TCP connection is a
session, as in MobileSim: when it ends the robot closes. The TCP port stands for the serial line, which
has one peer: while one client drives an open session a second connection is refused; a client with no
live session (it sent CLOSE and kept its socket, as ARIA does after disconnect(), or it never opened,
or it went silent past the watchdog) is dropped for a newcomer. The pty models the baud rate too: when the
line's rate (which the client sets with termios) differs from the robot's, bytes arrive as garbage in
both directions, so HOSTBAUD and the "stuck baud" recovery can be tested. Faults can be put on the
firmware by hand, as the SIP reports them: the STOP button, pressed bumpers, wheels held stalled
(flags only: the simulated robot moves as commanded; a collision sets stall and bumpers itself).

The CONFIGpac is a real P3-DX's: its *Top* limits (`FlashTops`) bound what SETV/SETRV/SETA/SETRA may
ask for and are at least the working values, and its serial number is a real-style one (``"SIM"``
makes ARIA treat the robot as MobileSim and skip connecting the laser; pass it to play MobileSim).

Implemented commands: PULSE, OPEN, CLOSE, ENABLE, SETA, SETV, SETO, ROTATE, SETRV, VEL, CONFIG,
RVEL, SETRA, SONAR, STOP, VEL2, HOSTBAUD, E_STOP, BATTEST. The others (MOVE, HEAD, DHEAD, the
accessories) are accepted and ignored, as MobileSim ignores what it does not implement.

Manual runs: ``python -m glassbot.sim.p3dx_emulator --pty /tmp/p3dx [--tcp 8101]``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import enum
import math
import os
import random
import signal
import termios
import tty
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from glassbot import log
from glassbot.drivers import arcos
from glassbot.drivers.arcos import Command
from glassbot.sim.clock import SimClock
from glassbot.sim.robot import RobotLimits, SimRobot
from glassbot.types import Pose2D

_log = log.get_logger(__name__)

SONAR_MAX_MM = 5000
# Sonar ranges in metres for (true pose, disc number); None = no echo (reported as the maximum).
SonarRange = Callable[[Pose2D, int], float | None]

# Real robots report a serial of letters and digits (a Seekur Jr says "SKRJ0063", rosaria#65). ARIA
# takes exactly "SIM" for MobileSim (and then skips the laser), so that is an option, not the default.
DEFAULT_SERIAL = "DX000001"
SIMULATOR_SERIAL = "SIM"


@dataclass(frozen=True, slots=True)
class FlashTops:
    """The FLASH *Top* limits (CONFIGpac RotVelTop, TransVelTop, RotAccTop, TransAccTop): the most a
    client may set with SETRV, SETV and SETA/SETRA (accel and decel alike; ARIA clamps both to the
    AccTop and warns). ARIA's params/p3dx-sh.p leaves the working values to the FLASH (0 = "use the
    robot's"); these are what P3-DX owners report from the robot: TransAccTop 2000 mm/s² and
    RotAccTop 300 °/s² (SOAR's simulator notes, "on robot"), TransVelTop 1500 mm/s and RotVelTop
    360 °/s (p2os launch files for ROS 2, "firmware ceilings, silently clamped by ARCOS")."""

    trans_vel_mm_s: int = 1500
    rot_vel_deg_s: int = 360
    trans_acc_mm_s2: int = 2000
    rot_acc_deg_s2: int = 300

    def check(self, limits: RobotLimits) -> None:
        """The working limits (the robot's FLASH defaults) must lie within the tops."""
        pairs = {
            "max_v": (limits.max_v * 1000, self.trans_vel_mm_s),
            "max_omega": (math.degrees(limits.max_omega), self.rot_vel_deg_s),
            "accel": (limits.accel * 1000, self.trans_acc_mm_s2),
            "decel": (limits.decel * 1000, self.trans_acc_mm_s2),
            "rot_accel": (math.degrees(limits.rot_accel), self.rot_acc_deg_s2),
            "rot_decel": (math.degrees(limits.rot_decel), self.rot_acc_deg_s2),
        }
        over = [f"{k} {v:.0f} > {top}" for k, (v, top) in pairs.items() if round(v) > top]
        if over:
            raise ValueError(f"the robot's limits exceed the FLASH tops: {', '.join(over)}")


_TERMIOS_SPEEDS: dict[int, int] = {
    getattr(termios, f"B{rate}"): rate for rate in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200)
}


class State(enum.Enum):
    WAIT = "wait"  # waiting for SYNC0
    SYNC0 = "sync0"  # echoed SYNC0, waiting for SYNC1
    SYNC1 = "sync1"  # echoed SYNC1, waiting for SYNC2
    READY = "ready"  # answered SYNC2, waiting for OPEN
    OPEN = "open"  # a client session: SIPs flow, commands act


class P3dxFirmware:
    """The robot's controller as a pure state machine: `receive()` client bytes, `poll()` for SIPs.

    Times are simulated seconds; both calls first step the robot up to that time.
    """

    def __init__(
        self,
        robot: SimRobot,
        *,
        name: str = "glassbot-sim",
        subclass: str = "p3dx-sh",
        serial_number: str = DEFAULT_SERIAL,
        tops: FlashTops | None = None,
        sip_cycle_s: float = 0.1,
        watchdog_s: float = 2.0,
        battery_v: float = 13.0,
        flash_baud: int = 9600,
        autobaud: bool = True,
        sonar_cycle_s: float = 0.04,
        sonar_range: SonarRange | None = None,
    ) -> None:
        if not 0.001 <= sip_cycle_s <= 0.255:
            raise ValueError(f"sip_cycle_s must be 0.001..0.255 s (a byte of ms), got {sip_cycle_s}")
        if flash_baud not in arcos.BAUD_TO_CODE:
            raise ValueError(f"flash_baud must be one of {sorted(arcos.BAUD_TO_CODE)}, got {flash_baud}")
        self.tops = tops if tops is not None else FlashTops()
        self.tops.check(robot.limits)
        self.robot = robot
        self.params = arcos.params_for(subclass)
        self.identity = arcos.RobotIdentity(name, "Pioneer", self.params.subclass)
        self.serial_number = serial_number
        self.sip_cycle_s = sip_cycle_s
        self.watchdog_s = watchdog_s
        self.battery_v = battery_v
        self.flash_baud = flash_baud
        self.baud = flash_baud
        self.autobaud = autobaud
        self.sonar_cycle_s = sonar_cycle_s
        self.sonar_range = sonar_range
        self.framer = arcos.Framer()
        self.state = State.WAIT
        self.motors_enabled = False
        self.sonar_on = False
        # The red STOP button on the robot: motors off, ENABLE refused, FLAGS bit 5 set.
        self.stop_button = False
        # Faults put on the robot by hand, in every SIP's stall/bumper word until released (see
        # `press_bumpers`, `hold_wheels`); a collision of the simulated robot sets them by itself.
        self.pressed_front = 0  # bit i: front bumper segment i
        self.pressed_rear = 0
        self.held_left = False
        self.held_right = False
        self._flash_limits = robot.limits
        self._v_set = 0.0  # the firmware's setpoints, m/s and rad/s
        self._w_set = 0.0
        self._trans_max_mm = round(robot.limits.max_v * 1000)
        self._rot_max_deg = round(math.degrees(robot.limits.max_omega))
        self._battest: float | None = None
        self._last_rx = 0.0
        self._next_sip = math.inf
        self._tripped: tuple[float, float] | None = None  # setpoints held while the watchdog stops us
        self._sonar_next = 0.0
        self._sonar_disc = 0
        self._blocked_at_sip = robot.blocked_steps
        # What tests and operators look at.
        self.sessions = 0
        self.sips_sent = 0
        self.watchdog_trips = 0
        self.commands: Counter[int] = Counter()  # command numbers received in open sessions
        self.ignored: Counter[int] = Counter()
        self.bad_commands = 0

    # ------------------------------------------------------------------ inputs

    def advance_to(self, t: float) -> None:
        """Step the robot to time `t`; if the watchdog falls due on the way, the robot stops there.

        A host that stalls longer than the watchdog (a paused simulator catching up) must not find
        the robot driven on its old setpoint all the while: a real robot stops after `watchdog_s`.
        """
        if self.state is State.OPEN and self._tripped is None:
            due = self._last_rx + self.watchdog_s
            if due < t:
                self.robot.advance_to(due)
                self._trip_watchdog(due)
        self.robot.advance_to(t)

    def receive(self, data: bytes, t: float) -> bytes:
        """Client bytes at time `t`; returns the bytes the robot answers at once."""
        self.advance_to(t)
        out: list[bytes] = []
        for packet in self.framer.feed(data):
            try:
                cmd = arcos.parse_command(packet)
            except arcos.ArcosError as err:
                self.bad_commands += 1
                _log.warning("emulator: bad command packet", error=str(err))
                continue
            out.append(self._handle(cmd, t))
        return b"".join(out)

    def poll(self, t: float) -> bytes:
        """Whatever falls due by time `t`: the watchdog, and the SIP of this cycle."""
        self.advance_to(t)
        if self.state is not State.OPEN:
            return b""
        if t < self._next_sip:
            return b""
        # One SIP per cycle; after a stall of the host, skip the cycles that were missed.
        self._next_sip += self.sip_cycle_s
        if self._next_sip <= t:
            self._next_sip = t + self.sip_cycle_s
        self.sips_sent += 1
        return arcos.encode_sip(self.sip(t))

    def next_event(self, t: float) -> float:
        """The next time `poll` has something to do (capped so the robot is stepped often)."""
        horizon = t + 0.05
        if self.state is not State.OPEN:
            return horizon
        due = min(horizon, self._next_sip)
        if self._tripped is None:
            due = min(due, self._last_rx + self.watchdog_s + 1e-6)
        return max(due, t)

    @property
    def session_live(self) -> bool:
        """A client drives an open session (it has not gone silent past the watchdog)."""
        return self.state is State.OPEN and self._tripped is None

    def press_stop_button(self, pressed: bool = True) -> None:
        """The red STOP button: cuts the motors at once; ENABLE is refused while it is pressed."""
        self.stop_button = pressed
        if pressed:
            self.motors_enabled = False
            self._v_set = self._w_set = 0.0
            self.robot.stop_now()

    def press_bumpers(self, front: int = 0, rear: int = 0) -> None:
        """Hold bumper segments pressed (bit i: segment i, as the SIP counts them); 0 releases."""
        self.pressed_front = front & ((1 << self.params.front_bumpers) - 1)
        self.pressed_rear = rear & ((1 << self.params.rear_bumpers) - 1)

    def hold_wheels(self, left: bool = True, right: bool = True) -> None:
        """Wheels held against their motors: the SIP reports them stalled until released."""
        self.held_left, self.held_right = left, right

    def end_session(self, t: float, why: str) -> None:
        """CLOSE, or the end of a TCP connection: motors off, SIPs stop, back to the sync state."""
        self.advance_to(t)
        if self.state is State.OPEN:
            _log.info("emulator: session closed", why=why, sips=self.sips_sent)
        self.state = State.WAIT
        self.motors_enabled = False
        self.sonar_on = False
        self._set(0.0, 0.0)
        self._tripped = None
        self._next_sip = math.inf
        self.baud = self.flash_baud
        self.framer.reset()

    # ------------------------------------------------------------------ packets

    def _handle(self, cmd: arcos.CommandPacket, t: float) -> bytes:
        if self.state is not State.OPEN:
            return self._handle_sync(cmd, t)
        self._last_rx = t
        self.commands[cmd.command] += 1
        if self._tripped is not None:
            # ARCOS revives on the next packet and accelerates back to the old setpoints.
            v, w = self._tripped
            self._tripped = None
            _log.info("emulator: watchdog released, resuming the last setpoints", v=v, omega=w)
            self._set(v, w)
        return self._handle_open(cmd, t)

    def _handle_sync(self, cmd: arcos.CommandPacket, t: float) -> bytes:
        n = cmd.command
        if n == arcos.SYNC0:
            self.state = State.SYNC0
            return arcos.encode_sync_echo(arcos.SYNC0)
        if n == arcos.SYNC1 and self.state is State.SYNC0:
            self.state = State.SYNC1
            return arcos.encode_sync_echo(arcos.SYNC1)
        if n == arcos.SYNC2 and self.state is State.SYNC1:
            self.state = State.READY
            return arcos.encode_sync2(self.identity)
        if n == Command.OPEN and self.state is State.READY:
            self._open(t)
            return b""
        # Out of sequence: start over, silently (the client times out and retries).
        self.state = State.WAIT
        return b""

    def _open(self, t: float) -> None:
        self.state = State.OPEN
        self.sessions += 1
        self.motors_enabled = False  # a real robot starts with its motors disabled
        self.sonar_on = True
        self.robot.limits = self._flash_limits
        self._trans_max_mm = round(self._flash_limits.max_v * 1000)
        self._rot_max_deg = round(math.degrees(self._flash_limits.max_omega))
        self._set(0.0, 0.0)
        self._last_rx = t
        self._tripped = None
        self._next_sip = t + self.sip_cycle_s
        self._sonar_next = t
        self._blocked_at_sip = self.robot.blocked_steps
        _log.info("emulator: session open", session=self.sessions)

    def _handle_open(self, cmd: arcos.CommandPacket, t: float) -> bytes:
        n, arg = cmd.command, cmd.arg
        iarg = arg if isinstance(arg, int) else None
        if n in (Command.PULSE, Command.OPEN):
            return b""
        if n == Command.CLOSE:
            self.end_session(t, "CLOSE")
            return b""
        if n == Command.CONFIG:
            return arcos.encode_config(self.config_pac())
        if n == Command.ENABLE and iarg is not None:
            self.motors_enabled = iarg != 0 and not self.stop_button
            if not self.motors_enabled:
                self._set(0.0, 0.0)
            return b""
        if n == Command.STOP:
            self._set(0.0, 0.0)
            return b""
        if n == Command.E_STOP:
            self._v_set = self._w_set = 0.0
            self.robot.stop_now()
            return b""
        if n == Command.SETO:
            self.robot.reset_odometry()
            return b""
        if n == Command.SONAR and iarg is not None:
            self.sonar_on = iarg != 0
            return b""
        if n == Command.HOSTBAUD and iarg in arcos.BAUD_CODES:
            self.baud = arcos.BAUD_CODES[iarg]
            _log.info("emulator: host baud switched", baud=self.baud)
            return b""
        if n == Command.BATTEST and iarg is not None:
            self._battest = iarg / 10.0 if iarg > 0 else None
            return b""
        if iarg is not None and self._handle_limits(n, iarg):
            return b""
        if iarg is not None and n in (Command.VEL, Command.RVEL, Command.ROTATE, Command.VEL2):
            if not self.motors_enabled:
                self.ignored[n] += 1  # no power to the motors: the command does nothing
                return b""
            if n == Command.VEL:
                self._set(self._clamp(iarg, self._trans_max_mm) / 1000.0, self._w_set)
            elif n == Command.VEL2:
                left, right = (w * self.params.vel2_divisor for w in arcos.vel2_split(iarg))
                v_mm = max(-self._trans_max_mm, min(self._trans_max_mm, (left + right) / 2.0))
                self._set(v_mm / 1000.0, (right - left) / 2.0 * self.params.diff_conv)
            else:
                self._set(self._v_set, math.radians(self._clamp(iarg, self._rot_max_deg)))
            return b""
        self.ignored[n] += 1
        return b""

    def _handle_limits(self, n: int, arg: int) -> bool:
        # ARCOS clamps each working limit to its FLASH top.
        lim = self.robot.limits
        top = self.tops
        if n == Command.SETV:
            self._trans_max_mm = min(abs(arg), top.trans_vel_mm_s)
            self.robot.limits = replace(lim, max_v=self._trans_max_mm / 1000.0)
        elif n == Command.SETRV:
            self._rot_max_deg = min(abs(arg), top.rot_vel_deg_s)
            self.robot.limits = replace(lim, max_omega=math.radians(self._rot_max_deg))
        elif n == Command.SETA and arg != 0:
            field = "accel" if arg > 0 else "decel"
            self.robot.limits = replace(lim, **{field: min(abs(arg), top.trans_acc_mm_s2) / 1000.0})
        elif n == Command.SETRA and arg != 0:
            field = "rot_accel" if arg > 0 else "rot_decel"
            self.robot.limits = replace(lim, **{field: math.radians(min(abs(arg), top.rot_acc_deg_s2))})
        else:
            return False
        return True

    @staticmethod
    def _clamp(value: int, limit: int) -> int:
        return max(-limit, min(limit, value))

    def _set(self, v: float, w: float) -> None:
        self._v_set, self._w_set = v, w
        if self._tripped is None:
            self.robot.command(v, w)

    def _trip_watchdog(self, t: float) -> None:
        self._tripped = (self._v_set, self._w_set)
        self.watchdog_trips += 1
        self.robot.command(0.0, 0.0)
        _log.warning("emulator: watchdog, no client packet, stopping", silent_s=round(t - self._last_rx, 3))

    # ------------------------------------------------------------------ server packets

    def sip(self, t: float) -> arcos.Sip:
        r, p = self.robot, self.params
        odo = r.odom_pose
        left, right = r.wheel_speeds()
        blocked = r.stalled or r.blocked_steps != self._blocked_at_sip
        self._blocked_at_sip = r.blocked_steps
        bits = 0
        if blocked:
            bits |= 0x0101  # both wheels stall
            if r.last_blocked_front:
                bits |= ((1 << p.front_bumpers) - 1) << 9
            else:
                bits |= ((1 << p.rear_bumpers) - 1) << 1
        bits |= self.pressed_front << 9 | self.pressed_rear << 1
        bits |= (0x0001 if self.held_left else 0) | (0x0100 if self.held_right else 0)
        flags = (
            (0x0001 if self.motors_enabled else 0)
            | (0x0002 if self.sonar_on else 0)
            | (0x0020 if self.stop_button else 0)
        )
        battery = round((self._battest if self._battest is not None else self.battery_v) * 10)
        th_units = ((round(odo.theta / p.angle_conv) + 2048) % 4096) - 2048
        return arcos.Sip(
            moving=r.moving,
            xpos=round(odo.x * 1000.0 / p.dist_conv) & 0xFFFF,
            ypos=round(odo.y * 1000.0 / p.dist_conv) & 0xFFFF,
            thpos=th_units,
            left_vel=round(left * 1000.0 / p.vel_conv),
            right_vel=round(right * 1000.0 / p.vel_conv),
            battery=min(battery, 255),
            stall_bumpers=bits,
            control=th_units,  # no heading servo: the setpoint follows the heading
            flags=flags,
            compass=0,
            sonars=self._sonar_readings(t),
            grip_state=0,
            anport=0,
            analog=0,
            digin=0,
            digout=0,
            battery_x10=battery,
            charge_state=0,
            rotvel=round(math.degrees(r.omega) * 10.0),
            fault_flags=0,
        )

    def _sonar_readings(self, t: float) -> tuple[tuple[int, int], ...]:
        """The discs fired since the last SIP, one every SonarCycle, in order 0..15."""
        if not self.sonar_on:
            self._sonar_next = t
            return ()
        readings: list[tuple[int, int]] = []
        while self._sonar_next <= t and len(readings) < 16:
            disc = self._sonar_disc
            rng = self.sonar_range(self.robot.true_pose, disc) if self.sonar_range is not None else None
            mm = SONAR_MAX_MM if rng is None else max(0, min(SONAR_MAX_MM, round(rng * 1000.0)))
            readings.append((disc, round(mm / self.params.range_conv)))
            self._sonar_disc = (disc + 1) % 16
            self._sonar_next += self.sonar_cycle_s
        if self._sonar_next <= t:
            self._sonar_next = t + self.sonar_cycle_s
        return tuple(readings)

    def config_pac(self) -> arcos.ConfigPac:
        top = self.tops
        return arcos.ConfigPac(
            robot_type=self.identity.robot_class,
            subtype=self.identity.subclass,
            serial_number=self.serial_number,
            four_mots=0,
            rot_vel_top=top.rot_vel_deg_s,
            trans_vel_top=top.trans_vel_mm_s,
            rot_acc_top=top.rot_acc_deg_s2,
            trans_acc_top=top.trans_acc_mm_s2,
            pwm_max=1000,
            name=self.identity.name,
            sip_cycle=round(self.sip_cycle_s * 1000),
            host_baud=arcos.BAUD_TO_CODE[self.flash_baud],
            aux1_baud=0,
            has_gripper=0,
            front_sonar=1,
            rear_sonar=0,
            low_battery=115,
            rev_count=16570,
            watchdog=round(self.watchdog_s * 1000),
            p2mpacs=1,
            stall_val=200,
            stall_count=100,
            joy_vel=300,
            joy_rvel=50,
            rot_vel_max=self._rot_max_deg,
            trans_vel_max=self._trans_max_mm,
            rot_accel=round(math.degrees(self.robot.limits.rot_accel)),
            rot_decel=round(math.degrees(self.robot.limits.rot_decel)),
            rot_kp=40,
            rot_kv=20,
            rot_ki=0,
            trans_accel=round(self.robot.limits.accel * 1000),
            trans_decel=round(self.robot.limits.decel * 1000),
            trans_kp=40,
            trans_kv=20,
            trans_ki=0,
            front_bumps=self.params.front_bumpers,
            rear_bumps=self.params.rear_bumpers,
            charger=0,
            sonar_cycle=round(self.sonar_cycle_s * 1000),
            autobaud=2 if self.autobaud else 0,
            has_gyro=0,
            drift_factor=0,
            aux2_baud=0,
            aux3_baud=0,
            ticks_mm=128,
            shutdown_volts=105,
            firmware_version="glassbot-emulator",
        )


# ------------------------------------------------------------------------------------------ transports


def _line_rate(fd: int) -> int | None:
    """The baud rate a client set on the pty (termios belongs to the tty, so any fd of it will do)."""
    try:
        return _TERMIOS_SPEEDS.get(termios.tcgetattr(fd)[5])
    except termios.error:
        return None


class _PtyLink:
    """The emulator's end of a pty; the client opens the slave by the symlink."""

    def __init__(self, emulator: P3dxEmulator, link_path: Path) -> None:
        self._emu = emulator
        self.link_path = link_path
        self.master, self._slave = os.openpty()
        # Raw and at the robot's rate before anyone can send a byte; we hold the slave open so that
        # the master never reads EIO between clients and the settings stay.
        tty.setraw(self._slave)
        attrs = termios.tcgetattr(self._slave)
        speed = getattr(termios, f"B{emulator.firmware.flash_baud}")
        attrs[4] = attrs[5] = speed
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self._slave)
        tmp = link_path.with_name(f".{link_path.name}.{os.getpid()}.tmp")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(self.device)
        tmp.replace(link_path)  # atomic: a client never sees a missing link
        self._garble = random.Random(0)
        self.garbled_in = 0
        self.dropped_out = 0
        asyncio.get_running_loop().add_reader(self.master, self._readable)

    def _baud_matches(self) -> bool:
        rate = _line_rate(self._slave)
        return rate is None or rate == self._emu.firmware.baud

    def _readable(self) -> None:
        try:
            data = os.read(self.master, 4096)
        except BlockingIOError:
            return
        except OSError as err:
            _log.warning("emulator: pty read failed", error=str(err))
            return
        if not data:
            return
        if not self._baud_matches():
            self.garbled_in += len(data)  # framing errors at the wrong rate: nothing usable arrives
            return
        self._emu._from_client(data)

    def write(self, data: bytes) -> None:
        if not self._baud_matches():
            data = self._garble.randbytes(len(data))
        try:
            n = os.write(self.master, data)
        except BlockingIOError:
            n = 0  # nobody reads the line: the bytes fall off the end of the cable
        except OSError as err:
            _log.warning("emulator: pty write failed", error=str(err))
            return
        self.dropped_out += len(data) - n

    def close(self) -> None:
        with contextlib.suppress(Exception):
            asyncio.get_running_loop().remove_reader(self.master)
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        with contextlib.suppress(OSError):
            if os.readlink(self.link_path) == self.device:
                self.link_path.unlink()


class _TcpLink(asyncio.Protocol):
    """One TCP client; its connection is one session (MobileSim's convention), and it has the line
    to itself: only the client that holds the line is heard and answered (`P3dxEmulator._admit`)."""

    def __init__(self, emulator: P3dxEmulator) -> None:
        self._emu = emulator
        self.transport: asyncio.Transport | None = None
        self.peer = "?"

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport
        self.peer = str(transport.get_extra_info("peername"))
        if not self._emu._admit(self):
            transport.close()

    def data_received(self, data: bytes) -> None:
        if self._emu._tcp_link is self:
            self._emu._from_client(data)

    def connection_lost(self, exc: Exception | None) -> None:
        if self._emu._tcp_link is self:  # a refused or replaced client's end is not the session's
            self._emu._tcp_link = None
            self._emu.firmware.end_session(self._emu.clock.now(), "TCP connection closed")

    def write(self, data: bytes) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.write(data)


class P3dxEmulator:
    """The firmware behind a pty symlink and/or a TCP port, stepped on a shared `SimClock`.

    Use as ``async with P3dxEmulator(robot, clock, pty_path="/tmp/p3dx") as emu:``. `tcp_port=0`
    picks a free port (see `tcp_address`). Extra keywords go to `P3dxFirmware`.

    On the pty the robot's bytes take their line time, as on the cable: a packet arrives whole once
    its last byte would have (10 bits a byte at the robot's baud rate, in host seconds whatever the
    clock's rate), and a packet waits for the one before it. A 45-byte SIP is in the host's hands
    47 ms after the firmware sampled it at 9600 baud.
    `line_time=False` delivers at once. The TCP port has no line time (MobileSim has none either).
    """

    def __init__(
        self,
        robot: SimRobot,
        clock: SimClock,
        *,
        pty_path: str | os.PathLike[str] | None = None,
        tcp_port: int | None = None,
        tcp_host: str = "127.0.0.1",
        line_time: bool = True,
        **firmware: Any,
    ) -> None:
        if pty_path is None and tcp_port is None:
            raise ValueError("give a pty_path, a tcp_port, or both")
        self.robot = robot
        self.clock = clock
        self.firmware = P3dxFirmware(robot, **firmware)
        self._pty_path = Path(pty_path) if pty_path is not None else None
        self._tcp_port = tcp_port
        self._tcp_host = tcp_host
        self._pty: _PtyLink | None = None
        self._server: asyncio.Server | None = None
        self._tcp_link: _TcpLink | None = None  # the TCP client that holds the line
        self.tcp_refused = 0
        self.tcp_taken_over = 0
        self._ticker: asyncio.Task[None] | None = None
        self.line_time = line_time
        self._line_free_at = -math.inf  # loop time at which the pty's line has sent what it was given
        self._on_the_line: set[asyncio.TimerHandle] = set()

    @property
    def pty_device(self) -> str | None:
        """The /dev/pts/N behind the symlink."""
        return self._pty.device if self._pty is not None else None

    @property
    def tcp_address(self) -> tuple[str, int]:
        if self._server is None:
            raise RuntimeError("the emulator has no TCP port (or is not started)")
        host, port = self._server.sockets[0].getsockname()[:2]
        return str(host), int(port)

    async def start(self) -> None:
        self.firmware.advance_to(self.clock.now())
        if self._pty_path is not None:
            self._pty = _PtyLink(self, self._pty_path)
        if self._tcp_port is not None:
            self._server = await self._serve_tcp()
        self._ticker = asyncio.create_task(self._tick(), name="p3dx-emulator")
        _log.info(
            "emulator: P3-DX ready",
            pty=str(self._pty_path) if self._pty_path else None,
            device=self.pty_device,
            tcp=self.tcp_address if self._server else None,
            subclass=self.firmware.params.subclass,
        )

    async def _serve_tcp(self) -> asyncio.Server:
        loop = asyncio.get_running_loop()
        return await loop.create_server(lambda: _TcpLink(self), self._tcp_host, self._tcp_port)

    async def close(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._ticker
            self._ticker = None
        if self._server is not None:
            self._server.close()
            if self._tcp_link is not None and self._tcp_link.transport is not None:
                self._tcp_link.transport.abort()
            with contextlib.suppress(asyncio.TimeoutError):
                async with asyncio.timeout(1.0):
                    await self._server.wait_closed()
            self._server = None
        for handle in self._on_the_line:
            handle.cancel()
        self._on_the_line.clear()
        if self._pty is not None:
            self._pty.close()
            self._pty = None

    async def __aenter__(self) -> P3dxEmulator:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    def _from_client(self, data: bytes) -> None:
        self._broadcast(self.firmware.receive(data, self.clock.now()))

    def _broadcast(self, data: bytes) -> None:
        if not data:
            return
        if self._pty is not None:
            self._to_pty(data)
        if self._tcp_link is not None:
            self._tcp_link.write(data)

    def _admit(self, link: _TcpLink) -> bool:
        """Whether a new TCP client gets the line. A serial line has one peer: bytes for two clients
        would mix, and one client's end would close the other's session. The newcomer is refused
        while the current client drives an open session; it takes over from one that holds none."""
        old = self._tcp_link
        if old is not None:
            fw = self.firmware
            if fw.session_live:
                self.tcp_refused += 1
                _log.warning("emulator: TCP client refused, another one drives the robot", peer=link.peer)
                return False
            self.tcp_taken_over += 1
            _log.info(
                "emulator: TCP client takes over the line from an idle one",
                peer=link.peer,
                idle_peer=old.peer,
                state=fw.state.value,
            )
            self._tcp_link = None
            if old.transport is not None:
                old.transport.close()
            fw.end_session(self.clock.now(), "TCP line taken over")
        self._tcp_link = link
        return True

    def _to_pty(self, data: bytes) -> None:
        if not self.line_time:
            assert self._pty is not None
            self._pty.write(data)
            return
        # The cable is real, whatever the simulation's rate: line time is host time.
        loop = asyncio.get_running_loop()
        done = max(loop.time(), self._line_free_at) + len(data) * 10.0 / self.firmware.baud
        self._line_free_at = done

        def arrive() -> None:
            self._on_the_line.discard(handle)
            if self._pty is not None:
                self._pty.write(data)

        handle = loop.call_at(done, arrive)
        self._on_the_line.add(handle)

    async def _tick(self) -> None:
        fw = self.firmware
        loop = asyncio.get_running_loop()
        while True:
            if self._pty is not None and self.line_time and (busy := self._line_free_at - loop.time()) > 0:
                # The firmware cannot hand the UART a SIP while the last one is still going out, so
                # it samples the next one when the line is free (only a clock rate > 2 fills a
                # 9600-baud line; the robot's own 10 SIPs/s use half of it).
                await asyncio.sleep(busy)
            now = self.clock.now()
            self._broadcast(fw.poll(now))
            await self.clock.sleep_until(fw.next_event(self.clock.now()))


# ---------------------------------------------------------------------------------------------- runner


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m glassbot.sim.p3dx_emulator",
        description="An emulated Pioneer P3-DX (ARCOS) on a pty symlink and/or a TCP port, for manual tests.",
    )
    p.add_argument("--pty", metavar="PATH", help="symlink to create for the serial port, e.g. /tmp/p3dx")
    p.add_argument("--tcp", metavar="PORT", type=int, help="also serve TCP (MobileSim uses 8101; 0 = any)")
    p.add_argument("--subclass", default="p3dx-sh", choices=sorted(arcos.PARAMS))
    p.add_argument("--name", default="glassbot-sim")
    p.add_argument("--serial", default=DEFAULT_SERIAL, help="CONFIGpac serial number (SIM: play MobileSim)")
    p.add_argument("--rate", type=float, default=1.0, help="simulated seconds per real second")
    p.add_argument("--watchdog", type=float, default=2.0, help="watchdog, simulated seconds")
    p.add_argument("--no-autobaud", action="store_true", help="refuse HOSTBAUD (CONFIGpac AutoBaud 0)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    args = p.parse_args(argv)
    if args.pty is None and args.tcp is None:
        p.error("give --pty PATH, --tcp PORT, or both")
    return args


async def _run(args: argparse.Namespace) -> None:
    clock = SimClock(rate=args.rate)
    robot = SimRobot()
    emulator = P3dxEmulator(
        robot,
        clock,
        pty_path=args.pty,
        tcp_port=args.tcp,
        name=args.name,
        serial_number=args.serial,
        subclass=args.subclass,
        watchdog_s=args.watchdog,
        autobaud=not args.no_autobaud,
    )
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with emulator:
        where = []
        if args.pty:
            where.append(f"pty {args.pty} -> {emulator.pty_device}")
        if args.tcp is not None:
            host, port = emulator.tcp_address
            where.append(f"tcp://{host}:{port}")
        print(f"P3-DX emulator ({args.subclass}) on {', '.join(where)}; Ctrl-C to stop", flush=True)
        await stop.wait()


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    log.setup(level=args.log_level)
    asyncio.run(_run(args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
