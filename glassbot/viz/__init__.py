"""The daemon seen live and recorded: a Foxglove WebSocket server and MCAP files of the same channels.

`open_viz(cfg)` gives the daemon its hooks. With the live view and the recording both off (the
default) they do nothing and foxglove-sdk is never imported: it is an optional dependency (extra
`viz`). `glassbot replay` reads the recordings back (glassbot.replay).
"""

from glassbot.viz.hooks import NullViz, Viz, VizError, open_viz, with_viz

__all__ = ["NullViz", "Viz", "VizError", "open_viz", "with_viz"]
