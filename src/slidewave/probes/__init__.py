"""Probes (point, gauge, line, extent, integral) and their CSV writer; see :mod:`.core`."""
from .core import (PROBE_TYPES, ExtentProbe, GaugeProbe, IntegralProbe, LineProbe, PointProbe,
                   Probe, axis_names, make_probe)
from .writer import ProbeWriter, read_probe_csv

__all__ = ["PROBE_TYPES", "Probe", "PointProbe", "GaugeProbe", "LineProbe", "ExtentProbe",
           "IntegralProbe", "make_probe", "axis_names", "ProbeWriter", "read_probe_csv"]
