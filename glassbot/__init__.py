"""glassbot: navigation for a Pioneer P3-DX with a SICK LMS100 among glass walls (Jung et al. 2020)."""

__version__ = "0.1.0"
