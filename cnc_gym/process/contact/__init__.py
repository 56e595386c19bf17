"""Tool-workpiece contact: the tool as a cloud of edge points, the workpiece as a surface.

The thesis (sec. 2.3, ch. 3) models "the cutting tool ... as a cloud of points to identify the
elements that interact with the workpiece moment by moment" and the workpiece as a surface
posed by the workpiece chain. Here:

* the workpiece is a **Z-map** (height field) on a regular grid in the workpiece frame
  (x, y in the table plane, z along the tool axis, pointing from the table to the spindle);
  it changes as it is cut, so a second pass over the same place cuts air;
* the tool is a **flat end mill** whose cutting edges are ``flutes x slices`` points on its
  periphery, rotating with the spindle angle (with an optional helix lag);
* for each tool position -- batched over N machines and M positions -- the module gives the
  engaged points, their uncut chip thickness h = f_z sin(phi), the chip cross-section, the
  axial depth of cut (the thesis's dh), the entry/exit angles and a contact flag.

Angles follow Altintas (*Manufacturing Automation*, 2nd ed., 2012, ch. 2): the immersion angle
phi of an edge point is measured clockwise (seen from the spindle) from the feed-normal axis
e_n, the point sits at centre + R (sin(phi) e_f + cos(phi) e_n), e_f being the feed direction
and e_n = e_z x e_f its left normal, and the spindle turns clockwise (M03) so phi grows with
time. The leading half phi in (0, pi) is where the edges meet uncut material; the Z-map is
evaluated as it was before the move (the design notes' "engagement from the height map as it
was before the pass"), and material is removed once per move, as the swept area of the cutter.

Units: metres and radians.

Modules: ``tool`` (the end mill and its edge cloud), ``zmap`` (the workpiece and its material
removal), ``engagement`` (edge points against the Z-map), ``moments`` (the moment tables) and
``lookup`` (a pass's engagement moments from the tables). Before cnc-gym 0.4 this package was
the module ``cnc_gym.contact``.
"""


from cnc_gym.process.contact.tool import EdgeCloud, EndMill, TWO_PI, edge_cloud
from cnc_gym.process.contact.zmap import ZMap, cut_arc, cut_line
from cnc_gym.process.contact.zmap import _batched, _frame, _lower, _window  # noqa: F401 (kernels the tests compile-check)
from cnc_gym.process.contact.engagement import EngagementMoments, EngagementProfile, POINT_DTYPE, PointEngagement, SCAN_INSET, engage_points, engagement_profile
from cnc_gym.process.contact.engagement import _engage  # noqa: F401 (kernels the tests compile-check)
from cnc_gym.process.contact.moments import MomentTables, TABLE_COUNTS_PER_REV, runout_chip_load
from cnc_gym.process.contact.moments import _build_tables, _cloud_arrays, _flute_weights, _point_sums, _profile_index  # noqa: F401 (kernels the tests compile-check)
from cnc_gym.process.contact.lookup import COMBINE_SHARE, EngagementLookup, LOOKUP_BLOCK, engagement_lookup, engagement_moments
from cnc_gym.process.contact.lookup import _combine, _combined_tables, _moments_block, _sample_moments, _unclipped  # noqa: F401 (kernels the tests compile-check)

__all__ = ["TWO_PI", "EndMill", "EdgeCloud", "edge_cloud", "ZMap", "cut_line", "cut_arc", "SCAN_INSET", "EngagementProfile", "engagement_profile", "POINT_DTYPE", "EngagementMoments", "PointEngagement", "engage_points", "TABLE_COUNTS_PER_REV", "MomentTables", "runout_chip_load", "EngagementLookup", "engagement_moments", "engagement_lookup", "COMBINE_SHARE", "LOOKUP_BLOCK"]
