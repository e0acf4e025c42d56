"""Loading the config: defaults, a round trip through a file, and every error path with its message."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest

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
