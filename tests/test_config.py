"""Loading the config: defaults, a round trip through a file, and every error path with its message."""

from __future__ import annotations

import asyncio
import math
import tracemalloc
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import pytest
from hypothesis import given
from hypothesis import strategies as st

from glassbot import config
from glassbot.cli import main


def test_defaults_are_table_1_and_the_hardware_defaults() -> None:
    cfg = config.Config()
    m = cfg.mapper
    assert (m.resolution_m, m.th_non_glass, m.th_glass, m.th_glass_surface, m.neighbor_r) == (
        0.15,
        5,
        1,
        3,
        1,
    )
    assert (m.d_min_m, m.d_max_m) == (0.5, 20.0)
    assert (cfg.lidar.host, cfg.lidar.port) == ("192.168.0.1", 2111)
    assert (cfg.lidar.scan_frequency_hz, cfg.lidar.angular_resolution_deg) == (25, 0.25)
    assert (cfg.base.port, cfg.base.baud) == ("/dev/ttyUSB0", 9600)
    assert cfg.version == 1


def test_config_is_frozen() -> None:
    cfg = config.Config()
    with pytest.raises(AttributeError):
        cfg.lidar.port = 1  # type: ignore[misc]


def test_round_trip_through_a_file(tmp_path: Path) -> None:
    original = msgspec.structs.replace(
        config.Config(),
        lidar=config.LidarConfig(
            host="10.0.0.7", port=2112, scan_frequency_hz=50, angular_resolution_deg=0.5
        ),
        mapper=config.MapperConfig(th_non_glass=6, neighbor_r=2),
    )
    path = tmp_path / "glassbot.yaml"
    config.save(original, path)
    assert config.load(path) == original


def test_empty_file_means_defaults(tmp_path: Path) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text("")
    assert config.load(path) == config.Config()


def test_partial_file_keeps_other_defaults(tmp_path: Path) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text("version: 1\nlidar:\n  host: 127.0.0.1\n")
    cfg = config.load(path)
    assert cfg.lidar.host == "127.0.0.1"
    assert cfg.lidar.port == 2111
    assert cfg.mapper == config.MapperConfig()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("lidar:\n  port: '2111'\n", "glassbot.yaml: $.lidar.port: expected int, got str"),
        ("lidar:\n  prot: 2111\n", "glassbot.yaml: $.lidar: object contains unknown field prot"),
        ("lidarr: {}\n", "glassbot.yaml: $: object contains unknown field lidarr"),
        ("lidar:\n  port: 70000\n", "glassbot.yaml: $.lidar.port: expected int <= 65535"),
        (
            "lidar:\n  scan_frequency_hz: 30\n",
            "glassbot.yaml: $.lidar.scan_frequency_hz: invalid enum value 30",
        ),
        ("version: 2\n", "glassbot.yaml: $.version: invalid enum value 2"),
        ("mapper:\n  th_glass: 5\n", "glassbot.yaml: $.mapper: th_glass must be below th_non_glass"),
        ("mapper:\n  resolution_m: -1\n", "glassbot.yaml: $.mapper.resolution_m: expected float > 0.0"),
        ("- a\n- b\n", "glassbot.yaml: $: expected a mapping of sections, got list"),
        ("lidar: [\n", "glassbot.yaml: not valid YAML (line 2, column 1)"),
        ("lidar: 3\n", "glassbot.yaml: $.lidar: expected object, got int"),
    ],
)
def test_errors_name_the_file_and_the_path(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text(text)
    with pytest.raises(config.ConfigError) as info:
        config.load(path)
    assert str(info.value).startswith(str(tmp_path / message))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("base:\n  port: 'tcp://'\n", "$.base: 'tcp://': expected tcp://host[:port]"),
        ("base:\n  port: 'tcp://x:99999'\n", "$.base: 'tcp://x:99999': Port out of range"),
        ("base:\n  host_baud: 1234\n", "$.base: host_baud must be 0 or one of [9600,"),
    ],
)
def test_a_base_the_driver_cannot_use_is_a_config_error(tmp_path: Path, text: str, message: str) -> None:
    # Before, the daemon retried such a base forever; now a driver's ValueError would crash it.
    path = tmp_path / "glassbot.yaml"
    path.write_text(text)
    with pytest.raises(config.ConfigError) as info:
        config.load(path)
    assert str(info.value).startswith(f"{path}: {message}")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(config.ConfigError, match="no such file"):
        config.load(tmp_path / "nope.yaml")


def test_unreadable_file(tmp_path: Path) -> None:
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(config.ConfigError, match="cannot read"):
        config.load(path)


def test_lookup_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    env_file = tmp_path / "env.yaml"
    env_file.write_text("lidar: {host: from-env}\n")
    cli_file = tmp_path / "cli.yaml"
    cli_file.write_text("lidar: {host: from-cli}\n")
    monkeypatch.setattr(config, "SYSTEM_CONFIG", tmp_path / "absent.yaml")
    monkeypatch.delenv(config.ENV_VAR, raising=False)
    assert config.load_effective() == (config.Config(), None)
    monkeypatch.setenv(config.ENV_VAR, str(env_file))
    assert config.load_effective()[0].lidar.host == "from-env"
    assert config.load_effective(cli_file)[0].lidar.host == "from-cli"


def test_system_file_is_used_when_present(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    system = tmp_path / "glassbot.yaml"
    system.write_text("base: {port: /dev/ttyS1}\n")
    monkeypatch.setattr(config, "SYSTEM_CONFIG", system)
    monkeypatch.delenv(config.ENV_VAR, raising=False)
    cfg, source = config.load_effective()
    assert (cfg.base.port, source) == ("/dev/ttyS1", system)


def test_cli_config_check_prints_effective_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text("lidar: {host: 10.1.2.3}\n")
    assert main(["config", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"from {path}" in out
    assert "host: 10.1.2.3" in out
    assert "th_non_glass: 5" in out


def test_cli_config_check_reports_error_and_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text("lidar: {port: abc}\n")
    assert main(["config", "check", str(path)]) == 2
    assert f"error: {path}: $.lidar.port: expected int, got str" in capsys.readouterr().err


# ---- non-finite numbers and the grid's memory ----------------------------------------------------


def _float_fields(t: msgspec.inspect.Type, path: str) -> Iterator[str]:
    """The path of every float field under a struct type, nested sections included."""
    if isinstance(t, msgspec.inspect.StructType):
        for f in t.fields:
            yield from _float_fields(f.type, f"{path}.{f.encode_name}")
    elif isinstance(t, msgspec.inspect.UnionType):
        for member in t.types:
            yield from _float_fields(member, path)
    elif isinstance(t, msgspec.inspect.FloatType):
        yield path


FLOAT_FIELDS = sorted(set(_float_fields(msgspec.inspect.type_info(config.Config), "$")))


def _document(path: str, value: float) -> dict[str, Any]:
    """{"lidar": {"mount": {"x": value}}} for "$.lidar.mount.x"."""
    keys = path.split(".")[1:]
    doc: dict[str, Any] = {keys[-1]: value}
    for key in reversed(keys[:-1]):
        doc = {key: doc}
    return doc


def test_the_float_fields_are_found() -> None:
    # The introspection behind the property below sees nested sections and annotated floats.
    assert {"$.lidar.mount.x", "$.mapper.resolution_m", "$.follower.max_v_m_s"} <= set(FLOAT_FIELDS)
    assert len(FLOAT_FIELDS) > 30


@given(path=st.sampled_from(FLOAT_FIELDS), value=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_every_float_field_rejects_nan_and_infinity(path: str, value: float) -> None:
    with pytest.raises(config.ConfigError) as info:
        config.from_mapping(_document(path, value), "glassbot.yaml")
    assert str(info.value) == f"glassbot.yaml: {path}: expected a finite number, got {value}"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("mapper:\n  resolution_m: .inf\n", "$.mapper.resolution_m"),
        ("mapper:\n  width_m: .inf\n", "$.mapper.width_m"),
        ("lidar:\n  mount: {theta: .nan}\n", "$.lidar.mount.theta"),
        ("base:\n  command_timeout_s: .inf\n", "$.base.command_timeout_s"),
        ("follower:\n  max_v_m_s: .inf\n", "$.follower.max_v_m_s"),
    ],
)
def test_cli_refuses_a_non_finite_value_with_its_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, key: str
) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text(text)
    assert main(["config", "check", str(path)]) == 2
    assert f"error: {path}: {key}: expected a finite number" in capsys.readouterr().err


def test_daemon_refuses_an_infinite_grid_before_it_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: `glassbot daemon` crashed in GridSpec.around with an OverflowError traceback (exit 1).
    path = tmp_path / "glassbot.yaml"
    path.write_text("mapper:\n  width_m: .inf\n")
    assert main(["daemon", "--config", str(path), "--state-dir", str(tmp_path)]) == 2
    assert "$.mapper.width_m: expected a finite number, got inf" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "size"),
    [
        ("mapper: {resolution_m: 0.005}\n", "30.5 GiB"),  # 10000 x 10000 cells
        ("mapper: {width_m: 10000, height_m: 10000}\n", "1.33 TiB"),
        ("mapper: {resolution_m: 1.0e-300, width_m: 1.0e+300}\n", "more than any memory"),
    ],
)
def test_a_grid_too_large_for_memory_is_refused_with_its_size(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, size: str
) -> None:
    path = tmp_path / "glassbot.yaml"
    path.write_text(text)
    assert main(["config", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"error: {path}: $.mapper: a grid of" in err
    assert f"needs {size}, over max_grid_mib (1024 MiB)" in err


def test_max_grid_mib_raises_the_cap() -> None:
    cfg = config.from_mapping({"mapper": {"resolution_m": 0.005, "max_grid_mib": 32768}})
    assert cfg.mapper.grid_shape() == (10000, 10000)


def test_the_grid_estimate_covers_what_the_daemon_allocates(tmp_path: Path) -> None:
    """GRID_BYTES_PER_CELL against the daemon's real peak: its maps, a full replan and a map save."""
    from glassbot import planner
    from glassbot.daemon import Daemon, warm_up

    cfg = config.from_mapping({"mapper": {"resolution_m": 0.05, "width_m": 20.0, "height_m": 20.0}})
    warm_up(cfg)  # numba's compiled code is not the grid's
    tracemalloc.start()
    try:
        daemon = Daemon(cfg, socket_path=tmp_path / "c.sock", state_dir=tmp_path)
        planner.plan(daemon.classes, (0.0, 0.0), (8.0, 8.0), grid=daemon.grid, config=cfg.planner)
        asyncio.run(daemon.save_map(tmp_path / "map"))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    cells = daemon.grid.width * daemon.grid.height
    assert peak / cells <= config.GRID_BYTES_PER_CELL
