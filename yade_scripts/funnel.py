# Units: SI
"""Funnel repose test (leymus2025: SC-104B-type repose-angle tester).

    yade -n -x yade_scripts/funnel.py RUN/params.json RUN/result.json

A conical funnel (outlet diameter, cone angle, a short nozzle, its outlet at
``funnel_outlet_height_m`` above a steel plate) is filled with the material while a facet
plug closes the outlet; the fill settles with numerical damping ("fast filling"), the plug
is removed when the fill has come to rest (its kinetic energy below ``fill_settle_ke_ratio``·M·g·d,
the material's own flow through the funnel then starts from rest as in the lab; quick opens
it at a looser threshold) and the material discharges onto the plate. The run stops when

- ``settled``: the funnel is empty and the pile's kinetic energy < ``settle_ke_ratio``·M·g·d;
- ``clogged``: no particle has left the funnel for ``clog_time_s`` while material remains
  in it (an arch over the outlet): no angle is measured;
- ``heap_reached_outlet``: the heap has grown up to the outlet and stopped the discharge
  (a fixed-height cone: the pile below the outlet is measured, with a warning);
- ``time_limit``.

The pile's angle (both flanks) is measured outside YADE from ``particles.npz``; particles
still in the funnel (above ``outlet_z_m``) are left out. Mixtures: see ``mixture.py``.
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))

import filling as fl
import mixture as mx
import numpy as np
import rig_common as rc
from yade import *
from yade import utils


def funnel_profile(p, top_z):
    """Meridian profile [(r, z)] of the funnel's inner wall, from the outlet up to ``top_z``."""
    r_out = p["funnel_outlet_diameter_m"] / 2.0
    r_top = p["funnel_top_diameter_m"] / 2.0
    z_out = p["funnel_outlet_height_m"]
    z_cone = z_out + p["funnel_pipe_length_m"]
    z_rim = z_cone + (r_top - r_out) * math.tan(math.radians(p["funnel_cone_angle_deg"]))
    profile = [(r_out, z_out)]
    if z_cone > z_out:
        profile.append((r_out, z_cone))
    profile.append((r_top, z_rim))
    if top_z > z_rim:
        profile.append((r_top, top_z))
    return profile, z_rim


def body():
    # 1. PARAMETERS
    run = rc.RigRun("funnel")
    p = run.p
    O.timingEnabled = p["engine_timing"] == "yes"
    z_out = p["funnel_outlet_height_m"]
    r_out = p["funnel_outlet_diameter_m"] / 2.0
    r_top = p["funnel_top_diameter_m"] / 2.0

    # 2. MATERIALS AND CONTACT MODEL
    contact = mx.make_contact(p)

    # 3. PARTICLES: loose fill inside the funnel (its top cylinder grows as needed)
    temps, items, tmat = mx.mixture_particle_list(
        p, contact, run.rng, count=int(p["particle_count"]), length_scale=p["coarse_grain_factor"]
    )
    _, z_rim = funnel_profile(p, 0.0)
    state = {"top": z_rim}
    gap = 1e-4 * r_top

    def accept(world, rad):
        rho = np.hypot(world[:, 0], world[:, 1])
        profile, _ = funnel_profile(p, state["top"])
        inside = rho < fl.profile_radius(world[:, 2], profile)
        clear = fl.profile_distance(rho, world[:, 2], profile) > rad + gap
        return bool(np.all(inside & clear & (world[:, 2] - rad > z_out + gap) & (world[:, 2] + rad < state["top"])))

    def sample(reach):
        rr = r_top * math.sqrt(run.rng.uniform())
        phi = run.rng.uniform(0.0, 2.0 * math.pi)
        return (rr * math.cos(phi), rr * math.sin(phi), run.rng.uniform(z_out, state["top"]))

    def grow():
        state["top"] += 0.1 * (state["top"] - z_out)

    placed, _, _ = fl.place(temps, items, accept, sample, run.rng, max_tries=int(p["fill_max_tries"]), grow=grow)
    ref_radius = float(np.median(np.concatenate([r for _, r in placed])))
    mx.append_particles(placed, items, tmat, contact, p["clump_discretization"])
    bodies = rc.dynamic_bodies()
    mass = rc.total_mass(bodies)
    d_mean = float(np.mean([2.0 * max(np.abs(w - w.mean(axis=0)).max(), r.max()) for w, r in placed]))
    fill_top = max(float((w[:, 2] + r).max()) for w, r in placed)

    # 4. RIG: plate (wall z = 0), funnel (facets), plug closing the outlet
    profile, _ = funnel_profile(p, max(state["top"], z_rim) * 1.02)
    plate = O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1, material=contact.wall_mat))
    funnel = O.bodies.append(fl.revolution_facets(profile, int(p["funnel_segments"]), contact.wall_mat))
    plug = O.bodies.append(fl.disc_facets(r_out * 1.001, z_out, int(p["funnel_segments"]), contact.wall_mat))
    contact.wall_ids = [plate] + list(funnel) + list(plug)
    if hasattr(contact, "refresh_bodies"):
        contact.refresh_bodies()
    O.engines = rc.standard_engines(contact, ref_radius, damping=p["fill_damping"])
    fl.keep_walls_apart(list(funnel) + list(plug))
    rc.set_timestep(p)

    e_ref = mass * rc.GRAVITY_M_S2 * d_mean
    chunk = rc.check_interval_steps(p)
    v_max = 50.0 + 10.0 * math.sqrt(2 * rc.GRAVITY_M_S2 * fill_top)
    flags = {"stop": None, "lost": 0, "opened": None, "last_exit": None, "out": 0, "empty_at": None}

    def check():
        run.sample_energy()
        rc.check_finite_and_bounded(v_max, 10.0)
        if O.time > p["max_sim_time_s"]:
            flags["stop"] = "time_limit"
        return fl.translational_energy(rc.dynamic_bodies())

    # 5. SIMULATE: the fill settles, the plug opens, the material discharges and settles
    fill_calm = rc.Calm(p["settle_window_s"])

    def fill_tick():
        ke = check()
        calm = fill_calm.update(ke < p["fill_settle_ke_ratio"] * e_ref and O.time > 0.05)
        return flags["stop"] or O.time >= p["fill_max_time_s"] or calm

    rc.run_until(fill_tick, chunk)
    fill_time = O.time
    for fid in plug:
        O.bodies.erase(fid)
    contact.wall_ids = [plate] + list(funnel)
    O.engines[3].damping = p["newton_damping"]
    flags["opened"] = flags["last_exit"] = O.time

    def census():
        """Particles below the outlet (discharged) and in the funnel; the heap's top under the outlet."""
        out, inside = 0, 0
        for b in rc.dynamic_bodies():
            if math.hypot(b.state.pos[0], b.state.pos[1]) > p["plate_half_width_m"]:
                O.bodies.erase(b.id, True)
                flags["lost"] += 1
                continue
            if b.state.pos[2] < z_out:
                out += 1
            else:
                inside += 1
        heap_top = 0.0
        for b in O.bodies:
            if b is not None and isinstance(b.shape, Sphere) and (b.dynamic or b.isClumpMember):
                x = b.state.pos
                if x[2] < z_out and math.hypot(x[0], x[1]) < r_out:
                    heap_top = max(heap_top, x[2] + b.shape.radius)
        return out + flags["lost"], inside, heap_top

    pile_calm = rc.Calm(p["settle_window_s"])

    def flow_tick():
        ke = check()
        calm = pile_calm.update(ke < p["settle_ke_ratio"] * e_ref)
        out, inside, heap_top = census()
        if out > flags["out"]:
            flags["out"], flags["last_exit"] = out, O.time
        if flags["stop"]:
            return True
        if inside == 0:
            if flags["empty_at"] is None:
                flags["empty_at"] = O.time
            if O.time - flags["empty_at"] > p["settle_min_time_s"] and calm:
                flags["stop"] = "settled"
        elif O.time - flags["last_exit"] > p["clog_time_s"]:
            flags["stop"] = "heap_reached_outlet" if heap_top > z_out - 2.0 * ref_radius else "clogged"
        return flags["stop"] is not None

    rc.run_until(flow_tick, chunk)
    stop = flags["stop"]
    out, inside, heap_top = census()

    # 6. MEASURE & WRITE (raw state; the angle is measured outside YADE)
    rec = rc.sphere_records()
    below = rec["positions"][:, 2] < z_out
    discharged_mass = sum(b.state.mass for b in rc.dynamic_bodies() if b.state.pos[2] < z_out)
    metrics = {
        "fill_time_s": fill_time,
        "opened_s": flags["opened"],
        "last_exit_s": flags["last_exit"],
        "funnel_empty_s": flags["empty_at"],
        "fill_top_m": fill_top,
        "outlet_z_m": z_out,
        "clogged": stop == "clogged",
        "heap_reached_outlet": stop == "heap_reached_outlet",
        "particles_discharged": out,
        "particles_in_funnel": inside,
        "discharged_mass_fraction": discharged_mass / mass if mass > 0 else 0.0,
        "pile_height_m": float((rec["positions"][below, 2] + rec["radii"][below]).max()) if below.any() else 0.0,
        "kinetic_energy_final_J": run.energy[-1][1],
        "kinetic_energy_ratio_final": run.energy[-1][1] / e_ref,
        "total_mass_kg": mass,
        "particles_lost": flags["lost"],
        "particle_size_m": d_mean,
        "outlet_to_particle_size": 2.0 * r_out / d_mean,
        "mass_fractions_requested": mx.mass_fractions(p),
        "mass_fractions_generated": mx.generated_mass_fractions(contact) if out + inside else [],
        "contact_pairs": contact.pair_summary(),
    }
    if p["engine_timing"] == "yes":
        metrics["engine_seconds"] = rc.engine_seconds()
    if hasattr(contact, "rolling_fix_cost"):
        metrics["rolling_fix_cost"] = contact.rolling_fix_cost()
    counts = {"particles": len(bodies), "spheres": int(len(rec["radii"]))}
    run.finish(metrics, stop, particles=rec, counts=counts)


rc.main(body)
