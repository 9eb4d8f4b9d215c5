"""Post-processing: granular runs (Paper I, sec. I.4-I.5), lid-driven cavities, impulse waves.

- ``granular``: Lode angle, ||D||, stress ratios MC/DP and MN/DP, dissipation T_dev:D and
  shear bands per cell (Figs. I.7-I.16); dissipated energy binned by Lode angle (Fig. I.17)
- ``profile``: pile thickness h(x), surface height z_s(x), runout and height, CSV output
- ``plots``: PNG figures of the above (matplotlib imported lazily; not imported here)
- ``incline``: the inertial number and Bagnold profile of a steady layer on an incline for any
  mu(I) law (not imported here)
- ``cavity``: centre lines of a lid-driven cavity against Ghia et al. (1982) (not imported here)
- ``waves``: the first crest of a gauge record (III.3.3), an inlet slide's dimensionless
  parameters (III.13-III.16) and the thesis' crest scaling (III.34-III.38) (not imported here)
"""
from .granular import (dissipation_by_lode, dissipation_rate, granular_fields,
                       stress_ratio_extremes)
from .profile import pile_profile, read_profile_csv, runout_and_height, write_profile_csv

__all__ = ["granular_fields", "dissipation_rate", "dissipation_by_lode", "stress_ratio_extremes",
           "pile_profile", "write_profile_csv", "read_profile_csv", "runout_and_height"]
