"""Free-surface judgement (paper section III.4).

density   surface if n*_i < beta n0                     (Koshizuka and Oka 1996)
quadrant  split the annulus r_in <= r < r_out around i into the quadrants
          (+,+), (+,-), (-,-), (-,+) of x_ij; surface if some quadrant holds
          quad_min particles or fewer                    (paper III.4)
and       density and quadrant: the annulus vetoes false surface particles
          [our reading of paper III.4]

Pressure-wall particles are judged by the same rule, except that with the
quadrant rule alone they use the density rule: the dummy layers end one
number-density radius below the deepest wall particle, so the annulus of a
deep wall particle always looks half empty.
"""

import taichi as ti

from ..kinds import FLUID, WALL
RULES = {"and": 0, "density": 1, "quadrant": 2}


@ti.kernel
def judge_surface(pos: ti.template(), kind: ti.template(), nd: ti.template(), start: ti.template(),
                  nbr: ti.template(), n0: float, beta: float, r_in: float, r_out: float, quad_min: ti.i32,
                  rule: ti.template(), surface: ti.template()):
    """surface[i] = 1 for fluid and wall particles judged at the free surface."""
    for i in pos:
        flag = 0
        if kind[i] == FLUID or kind[i] == WALL:
            by_density = nd[i] < beta * n0
            q0, q1, q2, q3 = 0, 0, 0, 0
            if ti.static(rule != 1):
                for k in range(start[i], start[i + 1]):
                    j = nbr[k]
                    x_ij = pos[j] - pos[i]
                    r2 = x_ij.dot(x_ij)
                    if r2 >= r_in * r_in and r2 < r_out * r_out:
                        if x_ij[0] >= 0.0:
                            if x_ij[1] >= 0.0:
                                q0 += 1
                            else:
                                q1 += 1
                        else:
                            if x_ij[1] < 0.0:
                                q2 += 1
                            else:
                                q3 += 1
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
