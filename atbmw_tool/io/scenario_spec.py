"""Reading a wind-tunnel scenario spec (``kind: wind_tunnel_scenario``, e.g. configs/wind_tunnel.yaml)."""

from __future__ import annotations

from pathlib import Path

from ..errors import AtbmwError, SpecError
from ..simulation.scenarios import WindTunnelScenario, scenario_from_dict
from .yamlio import read_yaml

__all__ = ["default_wind_tunnel_spec", "load_wind_tunnel_scenario"]


def default_wind_tunnel_spec() -> Path:
    """``configs/wind_tunnel.yaml`` of the source checkout: the documented scenario.

    Returns
    -------
    Path

    Examples
    --------
    >>> default_wind_tunnel_spec().name
    'wind_tunnel.yaml'
    """
    return Path(__file__).resolve().parents[2] / "configs" / "wind_tunnel.yaml"


def load_wind_tunnel_scenario(path: str | Path) -> WindTunnelScenario:
    """The scenario of the spec file ``path``; errors name the file and the field.

    Parameters
    ----------
    path : str or Path
        A YAML spec with ``kind: wind_tunnel_scenario`` and fields of
        [WindTunnelScenario][atbmw_tool.WindTunnelScenario].

    Returns
    -------
    WindTunnelScenario

    Examples
    --------
    >>> load_wind_tunnel_scenario(default_wind_tunnel_spec()).wind_speed
    20.0
    """
    data = read_yaml(path)
    kind = data.get("kind")
    if kind != "wind_tunnel_scenario":
        raise SpecError(f"this is a {kind!r} spec, expected 'wind_tunnel_scenario'", source=str(path),
                        field="kind")
    try:
        return scenario_from_dict(data)
    except AtbmwError as exc:
        raise SpecError(exc.message, source=str(path), field=exc.field, hint=exc.hint) from None
