"""Numbers the numpy collision kernels and the compiled one share."""

EPS = 1e-12  # a squared length or a determinant below it counts as zero

# the kinds of pair the compiled kernel tells apart

ROUND = 0  # capsule or sphere against capsule or sphere
ROUND_PLANE = 1  # capsule or sphere (i) against a fixed half space (j)
OTHER = 2  # a box or a cylinder among the two: bounded there, measured by numpy when near
OTHER_PLANE = 3  # a box (i) against a half space (j): likewise
