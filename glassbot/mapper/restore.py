"""A saved map's counters back into a mapper, so that the daemon carries on mapping into it."""

from __future__ import annotations

from typing import Any

import numpy.typing as npt

from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.transparent import TransparentMapper


def restore_mapper(
    mapper: GlassAwareMapper | TransparentMapper, layers: dict[str, npt.NDArray[Any]]
) -> list[str]:
    """Copy the saved `layers` (`mapper.layers()` of a save) into a fresh mapper on the same grid;
    returns the names of the layers the save lacks. The glass-aware mapper gets its direct and ghost
    echo counts and its pane cells back, not its pane hypotheses: panes it confirms anew redraw the
    pane cells."""
    if isinstance(mapper, TransparentMapper):
        return mapper.restore(layers)
    missing = mapper.paper.restore(layers)
    for name, target in (("hits", mapper.hits), ("ghosts", mapper.ghosts), ("panes", mapper.pane_cells)):
        if name in layers and layers[name].shape == mapper.spec.shape:
            target[...] = layers[name]
        else:
            missing.append(name)
    # The echoes' statistics (saves before them lack some: nowhere in their cells known, the planner
    # takes whole squares; no RSSI, every cell counts as specular, as with a device that sends none).
    restored: set[str] = set()
    for name, where in mapper.echo_statistics().items():
        saved = layers.get(name)
        if saved is not None and saved.shape == mapper.spec.shape:
            where[...] = saved
            restored.add(name)
    mapper.echoes_restored("hit_bright_mask" in restored)
    return missing
