"""What of a mapper's map the matcher may match against (its direct, confirmed obstacles), and what
it must not (glass and ghosts).

The paper's mapper (`TransparentMapper`) offers its OBSTACLE class alone. The glass-aware mapper
also knows its pane cells, how many echoes of each cell were ghosts (mirror images through a pane
it found) and how many direct, and the panes as segments: pane cells and cells with more ghosts than
direct echoes are no targets, a beam that ends in one or crosses a pane is not matched.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.localization.field import MatchMap
from glassbot.localization.matcher import Glass
from glassbot.mapper.glass_aware import GlassAwareMapper


def glass_of(mapper: object) -> Glass:
    """The glass layers of a mapper that has them (flat views, not copies), else none."""
    if not isinstance(mapper, GlassAwareMapper):
        return Glass.none()
    segments = np.array(mapper.panes(), dtype=np.float64).reshape(-1, 4)
    return Glass(
        mapper.pane_cells.reshape(-1),
        mapper.ghosts.reshape(-1),
        mapper.hits.reshape(-1),
        segments,
    )


def update_targets(mm: MatchMap, mapper: object, classes: npt.NDArray[np.int8]) -> Glass:
    """The match map's targets from the mapper's classes (and glass layers); returns those layers."""
    glass = glass_of(mapper)
    if glass.panes.shape[0]:
        mm.update(classes, glass.panes, glass.ghosts, glass.hits)
    else:
        mm.update(classes)
    return glass
