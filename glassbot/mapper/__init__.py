"""Mapping: grid geometry, the paper's WDC/SDC mapper, the raw-LRF baseline, metrics, map files."""

from glassbot.mapper.grid import Cell, CellClass, GridSpec

__all__ = ["Cell", "CellClass", "GridSpec"]
