# Units: SI
"""Cylinder lifting test (seeds 000 and 001).

    yade -n -x yade_scripts/cylinder_lift.py RUN/params.json RUN/result.json

A steel cylinder standing on a steel plate is filled with the material (placed without
overlap in a loose column, settled with numerical damping: "fast filling"), then lifted
at ``lift_speed_m_s`` with the test's own damping (``newton_damping``, 0 by default). When
the cylinder's bottom has cleared the material it is removed, and the run stops once the
pile's kinetic energy has fallen below ``settle_ke_ratio * M g d``. The pile's angle is
measured outside YADE, from ``particles.npz``.
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))

import mixture as mx
import numpy as np
import particles as pm
import rig_common as rc
from yade import *
from yade import geom, utils


def body():
    # 1. PARAMETERS
    run = rc.RigRun("cylinder_lift")
    p = run.p
    R, H = p["cylinder_radius_m"], p["cylinder_height_m"]

    # 2. MATERIALS AND CONTACT MODEL
    contact = mx.make_contact(p)  # rig_common.Contact for one material

    # 3. PARTICLES: loose column inside the cylinder
    temps, items, tmat = mx.mixture_particle_list(p, contact, run.rng, count=int(p["particle_count"]))
    solid = sum(pm.template_volume_m3(temps[i]) * s**3 for i, s in items)
    start = solid / (math.pi * R * R * 0.15)
    placed, column = pm.fill_cylinder(temps, items, R, 0.0, run.rng, start_height_m=start)
    ref_radius = float(np.median(np.concatenate([r for _, r in placed])))
    mx.append_particles(placed, items, tmat, contact, p["clump_discretization"])
    bodies = rc.dynamic_bodies()
    mass = rc.total_mass(bodies)
    size = 2.0 * ref_radius
    d_mean = float(np.mean([2.0 * max(np.abs(w - w.mean(axis=0)).max(), r.max()) for w, r in placed]))

    # 4. RIG: plate (infinite wall z = 0) and the cylinder (facets, open ends)
    tube = max(H, column * 1.05)
    plate = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1, material=contact.wall_mat))
    cyl = O.bodies.append(
        geom.facetCylinder((0, 0, tube / 2.0), R, tube, segmentsNumber=int(p["cylinder_segments"]), wallMask=4, material=contact.wall_mat)
    )
    contact.wall_ids = [plate] + list(cyl)
    if p["cylinder_wall_adhesive"] == "no":
        # wet material would stick to the tube and rise with it instead of forming a pile
        contact.dry_wall_ids = set(cyl)
    lift = TranslationEngine(ids=list(cyl), translationAxis=(0, 0, 1), velocity=0.0, label="lift")
    O.engines = rc.standard_engines(contact, ref_radius, extra=[lift], damping=p["fill_damping"])
    rc.set_timestep(p)

    e_ref = mass * rc.GRAVITY_M_S2 * size
    chunk = rc.check_interval_steps(p)
    limit = p["max_sim_time_s"]
    v_max = 50.0 + 10.0 * math.sqrt(2 * rc.GRAVITY_M_S2 * column)

    state = {"stop": None, "lost": 0, "phase": "fill"}

    def check():
        ke = run.sample_energy()
        rc.check_finite_and_bounded(v_max, 10.0)
        if O.time > limit:
            state["stop"] = "time_limit"
        return ke

    # 5. SIMULATE: the fill settles, the cylinder lifts, the pile settles
    fill_calm = rc.Calm(p["settle_window_s"])

    def fill_tick():
        ke = check()
        calm = fill_calm.update(ke < p["settle_ke_ratio"] * e_ref and O.time > 0.05)
        return state["stop"] or O.time >= p["fill_max_time_s"] or calm

    rc.run_until(fill_tick, chunk)
    fill_time = O.time
    fill_top = max(b.state.pos[2] for b in O.bodies if isinstance(b.shape, Sphere)) + ref_radius
    newton = O.engines[3]
    newton.damping = p["newton_damping"]
    lift.velocity = p["lift_speed_m_s"]
    lift_start = O.time

    def lift_tick():
        check()
        # cleared: the cylinder's bottom is above every particle still inside its radius
        bottom = (O.time - lift_start) * p["lift_speed_m_s"]
        inside = [b.state.pos[2] + b.shape.radius for b in O.bodies
                  if isinstance(b.shape, Sphere) and math.hypot(b.state.pos[0], b.state.pos[1]) < R + b.shape.radius]
        return state["stop"] or bottom > max(inside, default=0.0) + ref_radius

    if state["stop"] is None:
        rc.run_until(lift_tick, chunk)
    for fid in cyl:
        O.bodies.erase(fid)
    contact.wall_ids = [plate]
    lift.dead = True
    clear_time = O.time

    pile_calm = rc.Calm(p["settle_window_s"])

    def settle_tick():
        ke = check()
        for b in rc.dynamic_bodies():
            if math.hypot(b.state.pos[0], b.state.pos[1]) > p["plate_half_width_m"]:
                O.bodies.erase(b.id, True)
                state["lost"] += 1
        calm = pile_calm.update(ke < p["settle_ke_ratio"] * e_ref)
        if state["stop"] is None and O.time - clear_time > p["settle_min_time_s"] and calm:
            state["stop"] = "settled"
        return state["stop"] is not None

    if state["stop"] is None:
        rc.run_until(settle_tick, chunk)
    stop, lost = state["stop"], state["lost"]

    # 6. MEASURE & WRITE (raw state; the angle is measured outside YADE)
    rec = rc.sphere_records()
    metrics = {
        "fill_time_s": fill_time,
        "lift_start_s": lift_start,
        "cylinder_cleared_s": clear_time,
        "fill_top_m": fill_top,
        "pile_height_m": float((rec["positions"][:, 2] + rec["radii"]).max()) if len(rec["radii"]) else 0.0,
        "kinetic_energy_final_J": run.energy[-1][1],
        "kinetic_energy_ratio_final": run.energy[-1][1] / e_ref,
        "total_mass_kg": mass,
        "particles_lost": lost,
        "particle_size_m": d_mean,
        "contact_pairs": contact.pair_summary(),
    }
    counts = {"particles": len(bodies), "spheres": int(len(rec["radii"]))}
    run.finish(metrics, stop, particles=rec, counts=counts)


rc.main(body)
