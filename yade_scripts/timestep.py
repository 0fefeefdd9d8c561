# Units: SI
"""The time step of a run: YADE's P-wave step, or the same step with clumps' real inertia.

Standard library and numpy only (the YADE part is :func:`clump_aware_pwave_step`, which
reads ``O.bodies``); a rig reaches it through ``rig_common.set_timestep``.

``timestep_basis = "sphere"`` (the default) is YADE's ``utils.PWaveTimeStep()``: the
smallest ``R / sqrt(E / rho)`` over all spheres. It treats every sphere as a free body of
its own mass, so a clump's smallest member (the 0.16 mm rim spheres of a 6-sphere seed
cluster, the 0.4 mm spheres of a straw rod) sets the step of the whole run although that
sphere moves with the clump's mass and inertia.

``timestep_basis = "clump"``: each clump member's step is the P-wave step of its radius
scaled by :func:`step_factor`, the square root of the smallest effective mass the clump
presents at a contact on that member (:func:`member_effective_mass`) over the same mode's
effective mass of a lone sphere of the member's size (``m`` along the normal, ``m / 3.5``
across it: a lone sphere turns), the case the P-wave step is made for. The contact
stiffness is the member's (it scales with its radius, as in the P-wave step); the mass it
drives is the clump's. Spheres that are no clump's member keep their own P-wave step
exactly, so a run without clumps gets the same step bit for bit (a member's step is rounded to 6
significant digits, :func:`portable`, so that every CPU takes the same one). A rod of 14 touching
spheres: factor 1.98 (its tip's normal mode); a pair: 1.08; a 0.16 mm rim sphere of a
7 mm seed cluster: tens (the step is then set by other particles).

Effective mass of a rigid body at a contact point ``p`` (from the centre of mass) in the
direction ``d``: ``1 / m_eff = 1/M + (p x d)^T J^-1 (p x d)`` (M the clump's mass, J its
inertia tensor). The smallest over every normal ``n`` (with ``p = c + R n`` on the member
of centre ``c`` and radius ``R``) and over the normal and tangential directions at it is
taken from :data:`DIRECTIONS` sample normals (a Fibonacci sphere); the tangential
stiffness is taken as the normal one (Mindlin's is 0.7-0.85 of it: conservative).
"""

import math

import numpy as np

#: sample normals per member for the smallest effective mass
DIRECTIONS = 200


def fibonacci_sphere(n):
    """``n`` nearly evenly spread unit vectors, shape ``(n, 3)``."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / n)
    azimuth = math.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)])


def _tangent_basis(normals):
    """Two unit vectors perpendicular to each normal, shapes ``(n, 3)`` each."""
    helper = np.where(np.abs(normals[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    e1 = np.cross(normals, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(normals, e1)


def member_effective_mass(mass_kg, inertia_kg_m2, offset_m, radius_m, directions=DIRECTIONS):
    """Smallest normal and tangential effective masses (kg) of a rigid body at one of its spheres.

    ``inertia_kg_m2``: the body's 3x3 inertia tensor about its centre of mass (or its three
    principal moments, with ``offset_m`` in the principal frame); ``offset_m``: the sphere's
    centre from the centre of mass; ``radius_m``: its radius. Returns ``(normal, tangential)``.

    >>> m, r = 1.0, 0.5                       # a lone sphere: m along the normal, m / 3.5 across
    >>> [round(x, 12) for x in member_effective_mass(m, [0.4 * m * r * r] * 3, [0.0, 0.0, 0.0], r)]
    [1.0, 0.285714285714]
    """
    inertia = np.asarray(inertia_kg_m2, dtype=float)
    if inertia.ndim == 1:
        inertia = np.diag(inertia)
    inverse = np.linalg.inv(inertia)
    normals = fibonacci_sphere(int(directions))
    points = np.asarray(offset_m, dtype=float)[None, :] + float(radius_m) * normals

    def form(u, v):
        return np.einsum("ni,ij,nj->n", u, inverse, v)

    arm = np.cross(points, normals)
    normal = 1.0 / mass_kg + form(arm, arm)
    # tangential: the largest inverse mass over t in span(e1, e2) is the larger eigenvalue
    # of the 2x2 form [[a, b], [b, c]] of (p x t)^T J^-1 (p x t), plus 1/M
    e1, e2 = _tangent_basis(normals)
    q1, q2 = np.cross(points, e1), np.cross(points, e2)
    a, b, c = form(q1, q1), form(q1, q2), form(q2, q2)
    tangential = 1.0 / mass_kg + 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
    return float(1.0 / normal.max()), float(1.0 / tangential.max())


#: a lone sphere's tangential effective mass over its mass: 1 / (1 + R^2 / (2/5 R^2))
LONE_TANGENTIAL = 1.0 / 3.5


def sphere_pwave_step(radius_m, young_pa, density_kg_m3):
    """YADE's P-wave step of one sphere: ``R / sqrt(E / rho)`` (s)."""
    return float(radius_m) / math.sqrt(float(young_pa) / float(density_kg_m3))


def step_factor(sphere_mass_kg, effective_masses_kg):
    """``sqrt`` of the smaller of (normal m_eff / m) and (tangential m_eff / (m / 3.5)).

    Each mode against the same mode of a lone sphere of that mass, for which the P-wave
    step is made: 1 for a lone sphere, more for a member of a bigger, stiffer-to-turn body.
    """
    normal, tangential = effective_masses_kg
    return math.sqrt(min(normal / sphere_mass_kg, tangential / (LONE_TANGENTIAL * sphere_mass_kg)))


def member_step(radius_m, young_pa, density_kg_m3, effective_masses_kg):
    """The P-wave step of a clump member of this radius scaled by :func:`step_factor` (s)."""
    sphere_mass = float(density_kg_m3) * 4.0 / 3.0 * math.pi * float(radius_m) ** 3
    return sphere_pwave_step(radius_m, young_pa, density_kg_m3) * step_factor(sphere_mass, effective_masses_kg)


def portable(step_s):
    """``step_s`` to 6 significant digits, the same on every CPU.

    The clump's inertia passes through numpy's 3 x 3 products and inverse, whose last bits
    depend on the BLAS kernel the CPU selects; a run's trajectory amplifies a step differing in
    its 16th digit into another pile (10 quick rice-straw piles read 35.1 deg on one machine and
    35.2 deg on another, seed by seed different, while default and fine, on YADE's own step,
    matched bit for bit). Rounded, the step differs only if it lies within that last bit of a
    rounding boundary.
    """
    return float("%.6g" % step_s)


def clump_aware_pwave_step():
    """The smallest step over the scene's spheres with clumps' inertia (s); needs YADE."""
    from yade import O, Sphere

    step = math.inf
    inertia_of = {}  # clump id -> its inertia tensor in the global frame (one per clump)
    for body in O.bodies:
        if body is None or not isinstance(body.shape, Sphere):
            continue
        mat = body.material
        if not (hasattr(mat, "young") and hasattr(mat, "density")):
            continue
        radius = body.shape.radius
        if body.isClumpMember:
            clump = O.bodies[body.clumpId]
            if body.clumpId not in inertia_of:
                matrix = clump.state.ori.toRotationMatrix()
                rot = np.array([[matrix[i, j] for j in range(3)] for i in range(3)])
                inertia_of[body.clumpId] = rot @ np.diag([clump.state.inertia[i] for i in range(3)]) @ rot.T
            offset = np.array([body.state.pos[i] - clump.state.pos[i] for i in range(3)])
            masses = member_effective_mass(clump.state.mass, inertia_of[body.clumpId], offset, radius)
            step = min(step, portable(member_step(radius, mat.young, mat.density, masses)))
        else:
            step = min(step, sphere_pwave_step(radius, mat.young, mat.density))
    return step
