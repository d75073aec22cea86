"""Numbers the numpy collision kernels and the compiled one share."""

EPS = 1e-12  # a squared length or a determinant below it counts as zero

# the kinds of pair the compiled kernel tells apart (column 4 of its pair table)
PLANE = 0  # a capsule, sphere or box against a fixed half space: its bound is exact
ROUND = 1  # capsule or sphere against capsule or sphere
ROUND_BOX = 2  # capsule or sphere (first) against a box
ROUND_CYLINDER = 3  # capsule or sphere (first) against a cylinder
OTHER = 4  # a box against a box or a cylinder: bounded there, measured by numpy when near

# the kernel's per-shape table: its frame, the core frame's rows 0..2 (12), the core's half
# extents (3), the radius and the bounding radius
SHAPE_COLUMNS = 18

# the compiled kernel's one flat table (float64; see PairBounds.kernel_table): a header of
# HEADER numbers (the counts of shapes, pairs and groups, then where the shapes, the pairs, the
# groups and the chain start; the chain's start is -1 in a table without one), then those
# blocks: SHAPE_COLUMNS per shape, PAIR_COLUMNS per pair, GROUP_COLUMNS per pair of bodies, and
# the chain (its number of joints, its packed (dof + 2) 4x4 numbers, its dof 3x3 aligns)
HEADER = 8
PAIR_COLUMNS = 7
GROUP_COLUMNS = 17
