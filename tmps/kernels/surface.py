"""Free-surface judgement (paper section III.4).

density   surface if n*_i < beta n0                     (Koshizuka and Oka 1996)
quadrant  split the annulus r_in <= r <= r_out around i into the quadrants
          (+,+), (+,-), (-,-), (-,+) of x_ij; surface if some quadrant holds
          quad_min particles or fewer                    (paper III.4)
          A neighbour on an axis (|x| or |y| below 1e-6 r_out) counts half in
          each of the two quadrants it borders, and both radii carry a
          relative allowance of 1e-6, so a perfect lattice gives four equal
          counts whatever the round-off: interior counts are 10.5 per quadrant
          on the staggered lattice and 9 on the square one for 2.1-4.0 l0
          (the ring at exactly 4 l0 included).
and       density and quadrant: the annulus vetoes false surface particles
          [our reading of paper III.4]

Pressure-wall particles are judged by the same rule, except that with the
quadrant rule alone they use the density rule: the dummy layers end one
number-density radius below the deepest wall particle, so the annulus of a
deep wall particle always looks half empty.
"""

import taichi as ti

from ..kinds import FLUID, WALL
from .launch import kernel

RULES = {"and": 0, "density": 1, "quadrant": 2}
ROUND_OFF = 1.0e-6  # relative allowance on the annulus radii and the axes


@kernel
def judge_surface(pos: ti.template(), kind: ti.template(), nd: ti.template(), start: ti.template(),
                  nbr: ti.template(), n0: float, beta: float, r_in: float, r_out: float, quad_min: ti.i32,
                  rule: ti.template(), surface: ti.template()):
    """surface[i] = 1 for fluid and wall particles judged at the free surface."""
    for i in pos:
        flag = 0
        if kind[i] == FLUID or kind[i] == WALL:
            by_density = nd[i] < beta * n0
            q0, q1, q2, q3 = 0.0, 0.0, 0.0, 0.0  # (+,+), (+,-), (-,-), (-,+)
            # the annulus is walked only where its verdict decides the flag: with ``and``, where the
            # density says surface; with ``quadrant``, for fluid particles (walls take the density's)
            walk = False
            if ti.static(rule == 0):
                walk = by_density
            elif ti.static(rule == 2):
                walk = kind[i] == FLUID
            if walk:
                lo2 = r_in * r_in * (1.0 - 2.0 * ROUND_OFF)
                hi2 = r_out * r_out * (1.0 + 2.0 * ROUND_OFF)
                eps = ROUND_OFF * r_out
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    if r2 >= lo2 and r2 <= hi2:
                        # share of the right (x > 0) and upper (y > 0) half: 1, 0 or 1/2 on an axis
                        right = 0.5 if ti.abs(x_ij[0]) < eps else (1.0 if x_ij[0] > 0.0 else 0.0)
                        up = 0.5 if ti.abs(x_ij[1]) < eps else (1.0 if x_ij[1] > 0.0 else 0.0)
                        q0 += right * up
                        q1 += right * (1.0 - up)
                        q2 += (1.0 - right) * (1.0 - up)
                        q3 += (1.0 - right) * up
            by_quadrant = ti.min(ti.min(q0, q1), ti.min(q2, q3)) <= quad_min
            if ti.static(rule == 0):
                flag = ti.cast(by_density and by_quadrant, ti.i32)
            elif ti.static(rule == 1):
                flag = ti.cast(by_density, ti.i32)
            else:
                if kind[i] == FLUID:
                    flag = ti.cast(by_quadrant, ti.i32)
                else:
                    flag = ti.cast(by_density, ti.i32)
        surface[i] = flag
