#!/usr/bin/env python3
"""A 2-D implicit finite-element peer of `trackdet pass --solver beam` (issue 11, goal 3).

One rail of a finite track: Euler-Bernoulli rail in 2-node Hermite beam elements (no shear, no
rotary inertia; trackdet's `--beam-theory euler` is the matched case), discrete rail seats at the
sleeper spacing (pad spring/damper, sleeper mass, ballast spring/damper to rigid ground, per-metre
values x spacing), the per-rail half vehicle as trackdet builds it (src/vehicle/model.rs: half of
every mass, inertia, spring, damper and friction level), unilateral Hertz contact P = (d/G)^1.5
(src/solver/elements.rs), and Hunt's dipped weld r = -d (1 - |x|/l)^2, d = alpha l / 4
(src/profile/defects.rs). Wheel loads move through the Hermite shape functions at each wheel.

Time integration: Newmark's average acceleration (beta = 1/4, gamma = 1/2; Newmark 1959) on the
whole coupled system at a fixed user step. The track is linear, so its effective matrix
K + 2C/dt + 4M/dt^2 is factorised once (scipy.sparse.linalg.splu); each step takes one solve with
five right-hand sides (the known part and a unit load at each wheel), which reduces the track to a
4x4 flexibility under the wheels, and Newton iterations on the small nonlinear system of the
vehicle (friction dampers by return mapping) and the Hertz contacts.

Displacements down positive (trackdet's convention), rail-top elevation r up positive, so the
irregularity under a wheel is z_t = -r and the contact compression is z_w - z_rail - z_t.

Usage: scripts/fe_peer.py --speed-kmh 96.56 --dt-s 25e-6 --json
       scripts/fe_peer.py --check
"""

import argparse
import json
import os
import sys
import time

# Single-threaded like trackdet's pass, and so that process_time is one core's time.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import tomllib  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402
from scipy.linalg.lapack import dgesv  # noqa: E402

GRAVITY_M_PER_S2 = 9.81
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_toml(kind, name):
    path = name if name.endswith(".toml") else os.path.join(ROOT, "data", kind, name + ".toml")
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        shipped = sorted(n[:-5] for n in os.listdir(os.path.join(ROOT, "data", kind)) if n.endswith(".toml"))
        sys.exit(f"fe_peer: {path}: no such {kind[:-1]} file (shipped: {', '.join(shipped)})")
    except tomllib.TOMLDecodeError as e:
        sys.exit(f"fe_peer: {path}: not valid TOML: {e}")


# ---------------------------------------------------------------------------------------------
# Vehicle: the per-rail model of src/vehicle/model.rs (bogie kind only).


class Vehicle:
    """Per-rail half vehicle in absolute coordinates (down positive, about the unloaded state).

    DOFs: body bounce, body pitch, then per bogie frame bounce and pitch, then the four
    wheelsets. An element's deflection is x = c . z (compression positive) and its force acts
    as -c P on the DOFs.
    """

    def __init__(self, data):
        if data.get("kind") != "bogie":
            raise SystemExit(f"fe_peer: only bogie vehicles are modelled, not {data.get('kind')}")
        half = 0.5
        a = data["semi_axle_spacing_m"]
        b = data["semi_bogie_spacing_m"]
        masses = [half * data["body_mass_kg"], half * data["body_pitch_inertia_kg_m2"]]
        bounce = [True, False]
        for _ in range(2):
            masses += [half * data["bogie_mass_kg"], half * data["bogie_pitch_inertia_kg_m2"]]
            bounce += [True, False]
        masses += [half * data["wheelset_mass_kg"]] * 4
        bounce += [True] * 4
        self.n = len(masses)
        self.mass = np.array(masses)
        self.weight = np.where(bounce, self.mass * GRAVITY_M_PER_S2, 0.0)
        self.wheel_dofs = np.arange(6, 10)
        self.offsets_m = np.array([0.0, 2 * a, 2 * b, 2 * b + 2 * a])
        self.hertz = data["hertz_coefficient_m_per_n_2_3"]
        k = np.zeros((self.n, self.n))
        c = np.zeros((self.n, self.n))
        friction = []  # (coupling vector, limit N, series stiffness N/m)

        def element(coupling, sdata):
            vec = np.zeros(self.n)
            for i, ci in coupling:
                vec[i] = ci
            if sdata.get("damper_series_stiffness_n_per_m", 0.0) > 0.0:
                raise SystemExit("fe_peer: dampers with series stiffness are not modelled")
            k[:] += half * sdata["stiffness_n_per_m"] * np.outer(vec, vec)
            c[:] += half * sdata.get("damping_n_s_per_m", 0.0) * np.outer(vec, vec)
            if sdata.get("friction_force_n", 0.0) > 0.0:
                friction.append(
                    (vec, half * sdata["friction_force_n"],
                     half * sdata["friction_series_stiffness_n_per_m"]))

        for bogie, sign in ((0, 1.0), (1, -1.0)):
            frame = 2 + 2 * bogie
            element([(0, 1.0), (1, sign * b), (frame, -1.0)], data["secondary"])
        for bogie in range(2):
            frame = 2 + 2 * bogie
            for axle, sign in ((0, 1.0), (1, -1.0)):
                wheel = 6 + 2 * bogie + axle
                element([(frame, 1.0), (frame + 1, sign * a), (wheel, -1.0)], data["primary"])
        self.k = k
        self.c = c
        if friction:
            self.fric_c = np.array([f[0] for f in friction])  # elements x dofs
            self.fric_limit = np.array([f[1] for f in friction])
            self.fric_k = np.array([f[2] for f in friction])
        else:
            self.fric_c = np.zeros((0, self.n))
            self.fric_limit = np.zeros(0)
            self.fric_k = np.zeros(0)

    def friction(self, z, offset):
        """Element forces, tangents and trial offsets of the friction dampers at z from the
        committed slider offsets (elastic-plastic return mapping, Hunt Fig 3.3)."""
        x = self.fric_c @ z
        trial = self.fric_k * (x - offset)
        over = np.abs(trial) > self.fric_limit
        force = np.where(over, np.sign(trial) * self.fric_limit, trial)
        tangent = np.where(over, 0.0, self.fric_k)
        new_offset = np.where(over, x - force / self.fric_k, offset)
        return force, tangent, new_offset


# ---------------------------------------------------------------------------------------------
# Track: Euler-Bernoulli rail on discrete rail seats.


class Track:
    """Rail nodes every h = spacing / per_bay from x = 0 to the rail length; DOFs (w, theta) per
    node, then one sleeper DOF per rail seat. Seats at every multiple of the spacing (the rail
    ends rest on the end seats, free in bending)."""

    def __init__(self, data, bays, per_bay, theory="timoshenko"):
        rail = data["rail"]
        self.ei = rail["bending_stiffness_n_m2"]
        self.m = rail["mass_kg_per_m"]
        self.theory = theory
        # Timoshenko: kGA from A = m / rho, rotary inertia rho I (as trackdet's modal rail).
        self.rho_i = rail["density_kg_per_m3"] * rail["second_moment_m4"]
        self.kga = rail["shear_coefficient"] * rail["shear_modulus_pa"] * self.m / rail[
            "density_kg_per_m3"]
        self.spacing = data["sleepers"]["spacing_m"]
        if data["sleepers"].get("offset_m", 0.0) != 0.0:
            raise SystemExit("fe_peer: sleeper offset must be 0")
        s = self.spacing
        self.kp = data["pad"]["stiffness_n_per_m2"] * s
        self.cp = data["pad"]["damping_n_s_per_m2"] * s
        self.ms = data["sleepers"]["mass_kg_per_m"] * s
        self.kb = data["ballast"]["stiffness_n_per_m2"] * s
        self.cb = data["ballast"]["damping_n_s_per_m2"] * s
        if data.get("ballast", {}).get("mass_kg", 0.0) or data.get("ballast", {}).get(
                "mass_kg_per_m", 0.0):
            raise SystemExit("fe_peer: ballast masses are not modelled")
        self.per_bay = per_bay
        self.elements = bays * per_bay
        self.h = s / per_bay
        self.length_m = bays * s
        nodes = self.elements + 1
        self.n_rail = 2 * nodes
        self.seats = bays + 1
        self.n = self.n_rail + self.seats
        self.seat_x = np.arange(self.seats) * s
        self.seat_node = np.arange(self.seats) * per_bay
        self.sleeper_dof = self.n_rail + np.arange(self.seats)
        self.rail_seat_dof = 2 * self.seat_node
        self._local = np.arange(4)
        self._assemble()

    def _assemble(self):
        h, ei, m = self.h, self.ei, self.m
        # Euler: phi = 0 gives the Hermite cubic element (no rotary inertia, as trackdet's
        # Euler option). Timoshenko: the interdependent-interpolation element, exact for a
        # beam loaded at its nodes; mass from its shape functions by Gauss quadrature.
        self.phi = 12 * ei / (self.kga * h * h) if self.theory == "timoshenko" else 0.0
        ke = ei / (h**3 * (1 + self.phi)) * np.array([
            [12, 6 * h, -12, 6 * h],
            [6 * h, (4 + self.phi) * h * h, -6 * h, (2 - self.phi) * h * h],
            [-12, -6 * h, 12, -6 * h],
            [6 * h, (2 - self.phi) * h * h, -6 * h, (4 + self.phi) * h * h]])
        points, weights = np.polynomial.legendre.leggauss(6)
        xi = 0.5 * (points + 1)
        nw = self.displacement_shapes(xi)  # points x 4
        me = m * h * (nw.T * (0.5 * weights)) @ nw
        if self.theory == "timoshenko":
            npsi = self.rotation_shapes(xi)
            me += self.rho_i * h * (npsi.T * (0.5 * weights)) @ npsi
        self.ke, self.me = ke, me
        e = np.arange(self.elements)
        dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)  # elements x 4
        rows = np.repeat(dofs, 4, axis=1).ravel()
        cols = np.tile(dofs, (1, 4)).ravel()
        n = self.n
        k = sp.coo_matrix((np.tile(self.ke.ravel(), self.elements), (rows, cols)),
                          shape=(n, n))
        mm = sp.coo_matrix((np.tile(self.me.ravel(), self.elements), (rows, cols)),
                           shape=(n, n))
        # Rail seats: pad between rail node and sleeper, ballast from sleeper to ground.
        r, s = self.rail_seat_dof, self.sleeper_dof
        pr = np.concatenate([r, r, s, s, s])
        pc = np.concatenate([r, s, r, s, s])
        ones = np.ones(self.seats)
        pad_pattern = np.concatenate([ones, -ones, -ones, ones])
        kseat = sp.coo_matrix(
            (np.concatenate([self.kp * pad_pattern, self.kb * ones]), (pr, pc)), shape=(n, n))
        cseat = sp.coo_matrix(
            (np.concatenate([self.cp * pad_pattern, self.cb * ones]), (pr, pc)), shape=(n, n))
        mseat = sp.coo_matrix((self.ms * ones, (s, s)), shape=(n, n))
        self.K = (k + kseat).tocsc()
        self.C = cseat.tocsc()
        self.M = (mm + mseat).tocsc()

    def displacement_shapes(self, xi):
        """Rail displacement shape functions (len(xi) x 4) on an element, xi in [0, 1]."""
        h, phi = self.h, self.phi
        xi2 = xi * xi
        xi3 = xi2 * xi
        out = np.empty((len(xi), 4))
        out[:, 0] = 2 * xi3 - 3 * xi2 - phi * xi + 1 + phi
        out[:, 1] = h * (xi3 - (2 + phi / 2) * xi2 + (1 + phi / 2) * xi)
        out[:, 2] = -2 * xi3 + 3 * xi2 + phi * xi
        out[:, 3] = h * (xi3 - (1 - phi / 2) * xi2 - (phi / 2) * xi)
        out *= 1.0 / (1 + phi)
        return out

    def rotation_shapes(self, xi):
        """Cross-section rotation shape functions of the Timoshenko element."""
        h, phi = self.h, self.phi
        out = np.empty((len(xi), 4))
        out[:, 0] = 6 / h * (xi * xi - xi)
        out[:, 1] = 3 * xi * xi - (4 + phi) * xi + 1 + phi
        out[:, 2] = 6 / h * (xi - xi * xi)
        out[:, 3] = 3 * xi * xi - (2 - phi) * xi
        return out / (1 + phi)

    def shapes(self, x):
        """Displacement shape values (wheels x 4) and rail DOFs (wheels x 4) at positions x."""
        if x.min() < 0.0 or x.max() > self.length_m:
            raise SystemExit("fe_peer: a wheel left the modelled rail")
        r = x * (1.0 / self.h)
        e = np.minimum(r.astype(np.int64), self.elements - 1)
        values = self.displacement_shapes(r - e)
        dofs = (2 * e)[:, None] + self._local
        return values, dofs

    def element_stiffness_by_quadrature(self):
        """EI int psi'^2 + kGA int (w' - psi)^2 (Euler: EI int w''^2) from the shape functions,
        differentiated exactly as cubics: must equal the closed-form element stiffness."""
        points, weights = np.polynomial.legendre.leggauss(6)
        xi = 0.5 * (points + 1)
        h = self.h
        sample = np.linspace(0.0, 1.0, 4)

        def derivative(shapes, order):
            coefficients = np.polyfit(sample, shapes(sample), 3)  # 4 x 4, exact for cubics
            return np.array([np.polyval(np.polyder(c, order), xi)
                             for c in coefficients.T]).T / h**order

        if self.theory == "timoshenko":
            gamma = derivative(self.displacement_shapes, 1) - self.rotation_shapes(xi)
            dpsi = derivative(self.rotation_shapes, 1)
            integrand = self.ei * np.einsum("pi,pj->pij", dpsi, dpsi) + \
                self.kga * np.einsum("pi,pj->pij", gamma, gamma)
        else:
            curvature = derivative(self.displacement_shapes, 2)
            integrand = self.ei * np.einsum("pi,pj->pij", curvature, curvature)
        return h * np.einsum("p,pij->ij", 0.5 * weights, integrand)

    def smeared(self):
        """The smeared support (pad and ballast in series, N/m^2) and its beta (1/m)."""
        kp, kb = self.kp / self.spacing, self.kb / self.spacing
        k = kp * kb / (kp + kb)
        return k, (k / (4 * self.ei)) ** 0.25


def hertz(compression, g):
    pos = np.maximum(compression, 0.0)
    root = np.sqrt(pos / g)
    return pos / g * root, np.where(compression > 0.0, 1.5 * root / g, 0.0)


def weld_irregularity(x, at_m, angle_rad, length_m):
    """z_t = -r (down positive) of Hunt's dipped weld at positions x."""
    depth = angle_rad * length_m / 4.0
    rest = np.maximum(1.0 - np.abs(x - at_m) / length_m, 0.0)
    return depth * rest * rest


# ---------------------------------------------------------------------------------------------
# Statics and the time loop.


def static_state(track, vehicle, x_wheels, zt, tol=1e-12):
    """Vehicle + track + Hertz at rest with the wheels at x_wheels: (u, z, P)."""
    lu = spla.splu(track.K)
    values, dofs = track.shapes(x_wheels)
    nw = len(x_wheels)
    rhs = np.zeros((track.n, nw))
    for j in range(nw):
        rhs[dofs[j], j] = values[j]
    g_cols = lu.solve(rhs)
    flex = np.einsum("ik,ikj->ij", values, g_cols[dofs])  # flex[i, j]: at wheel i, load j
    # First guess: rigid-support wheel loads (Q1 = Q2 per bogie, S1 = S2 per body: W/8 each).
    p = np.full(nw, vehicle.weight.sum() / nw)
    nv = vehicle.n
    wd = vehicle.wheel_dofs
    e = np.zeros((nv, nw))
    e[wd, np.arange(nw)] = 1.0
    z = np.zeros(nv)
    z[wd] = flex @ p + vehicle.hertz * p ** (2.0 / 3.0) + zt
    free = np.setdiff1d(np.arange(nv), wd)
    kv = vehicle.k
    z[free] = np.linalg.solve(kv[np.ix_(free, free)],
                              vehicle.weight[free] - kv[np.ix_(free, wd)] @ z[wd])
    for _ in range(50):
        delta = z[wd] - flex @ p - zt
        force, tangent = hertz(delta, vehicle.hertz)
        r1 = kv @ z + e @ p - vehicle.weight
        r2 = p - force
        jac = np.block([[kv, e], [-tangent[:, None] * e.T, np.eye(nw) + tangent[:, None] * flex]])
        step = np.linalg.solve(jac, -np.concatenate([r1, r2]))
        z += step[:nv]
        p += step[nv:]
        if np.max(np.abs(step[nv:])) < tol * np.max(np.abs(p)):
            break
    else:
        raise SystemExit("fe_peer: the static Newton did not converge")
    u = g_cols @ p
    return u, z, p


def run_pass(args, track, vehicle, report_histories=False):
    """One pass at the fixed step args.dt_s; returns the summary dict."""
    t_setup = time.process_time()
    dt, v = args.dt_s, args.speed_kmh / 3.6
    # Geometry coordinate X (trackdet's, weld at X = at_m) on the rail at x = X + shift, the
    # shift a whole number of bays so that the seats sit where trackdet's sleepers do.
    s = track.spacing
    travel = args.travel_m
    vlen = vehicle.offsets_m[-1]
    span = vlen + travel
    margin = 0.5 * (track.length_m - span)
    if margin < 4 * s:
        raise SystemExit("fe_peer: the rail is too short for the vehicle and the travel")
    front0_x = margin + vlen  # front axle's start on the rail
    shift = round((front0_x - args.start_x_m) / s) * s
    front0_x = args.start_x_m + shift
    weld_x = args.weld_at_m + shift
    steps = int(round(travel / (v * dt)))

    def positions(t):
        return front0_x + v * t - vehicle.offsets_m

    def irregularity(x):
        if args.angle_mrad == 0.0:
            return np.zeros_like(x)
        return weld_irregularity(x, weld_x, 1e-3 * args.angle_mrad, args.weld_length_m)

    x0 = positions(0.0)
    u, z, p = static_state(track, vehicle, x0, irregularity(x0))
    static_p = p.copy()
    n, nv, nw = track.n, vehicle.n, len(vehicle.wheel_dofs)
    ud = np.zeros(n)
    udd = np.zeros(n)
    zd = np.zeros(nv)
    zdd = np.zeros(nv)
    # Newmark average acceleration: effective matrices.
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    keff = (track.K + a1 * track.C + a0 * track.M).tocsc()
    lu = spla.splu(keff)
    kv_eff = vehicle.k + a1 * vehicle.c + a0 * np.diag(vehicle.mass)
    wd = vehicle.wheel_dofs
    e = np.zeros((nv, nw))
    e[wd, np.arange(nw)] = 1.0
    offset = vehicle.fric_c @ z  # friction dampers carry nothing at rest
    rhs = np.zeros((n, 1 + nw), order="F")
    wcols = np.arange(1, 1 + nw)[:, None]
    sl_dof = track.sleeper_dof
    # Sleepers whose peaks count: those the wheels pass over.
    counted = (track.seat_x >= x0[-1] - s) & (track.seat_x <= front0_x + travel + s)
    peak_ballast = np.full(track.seats, -np.inf)
    peak_p = p.copy()
    min_p = p.copy()
    newton_total = 0
    history = [] if report_histories else None
    eye = np.eye(nw)
    jac = np.zeros((nv + nw, nv + nw))
    jac[nv:, nv:] = eye
    jac[:nv, nv:] = e
    # Loop-invariant pieces of the vehicle/contact Newton system.
    g = vehicle.hertz
    fc, fct, flim, fk = vehicle.fric_c, vehicle.fric_c.T, vehicle.fric_limit, vehicle.fric_k
    mass, cv, weight = vehicle.mass, vehicle.c, vehicle.weight
    kb, cb = track.kb, track.cb
    mc = sp.hstack([track.M, track.C]).tocsr()  # b_t = M (...) + C (...) in one product
    tol_p, tol_z = 1e-9 * static_p[0], 1e-12
    wheel_dofs = track.shapes  # bound method, looked up once
    residual = np.empty(nv + nw)
    t_loop = time.process_time()
    for step in range(1, steps + 1):
        t = step * dt
        x = front0_x + v * t - vehicle.offsets_m
        values, dofs = wheel_dofs(x)
        zt = irregularity(x)
        # Track: known part and unit wheel loads in one five-column solve.
        rhs[:, 0] = mc @ np.concatenate([a0 * u + (2 * a1) * ud + udd, a1 * u + ud])
        rhs[:, 1:] = 0.0
        rhs[dofs, wcols] = values
        sol = lu.solve(rhs)
        base = np.einsum("jk,jk->j", values, sol[dofs, 0])
        flex = np.einsum("ik,ikj->ij", values, sol[dofs, 1:])
        # Vehicle + contacts: Newton on (z, P), friction by return mapping.
        bv = weight + mass * (a0 * z + (2 * a1) * zd + zdd) + cv @ (a1 * z + zd)
        zn = z + dt * zd
        pn = p.copy()
        for it in range(30):
            xf = fc @ zn
            trial = fk * (xf - offset)
            over = np.abs(trial) > flim
            fforce = np.where(over, np.copysign(flim, trial), trial)
            delta = zn[wd] - base - flex @ pn - zt
            root = np.sqrt(np.maximum(delta, 0.0) / g)
            residual[:nv] = kv_eff @ zn + fct @ fforce + e @ pn - bv
            residual[nv:] = pn - np.maximum(delta, 0.0) / g * root
            tangent = 1.5 * root / g
            jac[:nv, :nv] = kv_eff + (fct * np.where(over, 0.0, fk)) @ fc
            jac[nv:, :nv] = -tangent[:, None] * e.T
            jac[nv:, nv:] = eye + tangent[:, None] * flex
            dx = dgesv(jac, residual)[2]
            zn -= dx[:nv]
            pn -= dx[nv:]
            if np.max(np.abs(dx[nv:])) < tol_p and np.max(np.abs(dx[:nv])) < tol_z:
                break
        else:
            raise SystemExit(f"fe_peer: Newton did not converge at t = {t:.6f} s")
        newton_total += it + 1
        # Commit the friction sliders and the exactly unilateral contact forces.
        _, _, offset = vehicle.friction(zn, offset)
        pn = hertz(zn[wd] - base - flex @ pn - zt, g)[0]
        un = sol[:, 0] + sol[:, 1:] @ pn
        udd_n = a0 * (un - u) - (2 * a1) * ud - udd
        ud = ud + (0.5 * dt) * (udd + udd_n)
        udd = udd_n
        u = un
        zdd_n = a0 * (zn - z) - (2 * a1) * zd - zdd
        zd = zd + (0.5 * dt) * (zdd + zdd_n)
        zdd = zdd_n
        z = zn
        p = pn
        np.maximum(peak_p, p, out=peak_p)
        np.minimum(min_p, p, out=min_p)
        np.maximum(peak_ballast, kb * u[sl_dof] + cb * ud[sl_dof], out=peak_ballast)
        if history is not None:
            history.append((t, x[0] - shift, *p))
        if not (p.max() < 20 * static_p[0]):
            raise SystemExit(f"fe_peer: divergence at t = {t:.6f} s")
    contact_loss = bool(np.any(min_p == 0.0))
    t_end = time.process_time()
    peak_ballast = np.where(counted, peak_ballast, -np.inf)
    return {
        "model": f"{track.theory} rail, 2-node elements, discrete rail seats, "
                 "Newmark average acceleration, Newton on Hertz contact",
        "vehicle": args.vehicle,
        "track": args.track,
        "speed_kmh": args.speed_kmh,
        "dt_s": dt,
        "steps": steps,
        "newton_iterations_per_step": newton_total / max(steps, 1),
        "dof": n + nv,
        "track_dof": n,
        "element_length_m": track.h,
        "rail_length_m": track.length_m,
        "travel_m": travel,
        "static_wheel_force_kn": float(static_p.mean() / 1e3),
        "peak_wheel_force_kn": (peak_p / 1e3).tolist(),
        "min_wheel_force_kn": (min_p / 1e3).tolist(),
        "contact_loss": contact_loss,
        "peak_ballast_force_kn": float(np.max(peak_ballast) / 1e3),
        "peak_ballast_sleeper_x_m": float(track.seat_x[np.argmax(peak_ballast)] - shift),
        "peak_ballast_per_sleeper_kn": [
            [float(track.seat_x[i] - shift), float(peak_ballast[i] / 1e3)]
            for i in np.flatnonzero(counted)],
        "cpu_setup_s": t_loop - t_setup,
        "cpu_loop_s": t_end - t_loop,
        "cpu_loop_per_step_us": 1e6 * (t_end - t_loop) / max(steps, 1),
        "history": history,
    }


# ---------------------------------------------------------------------------------------------
# Self-checks against closed forms.


def check(args):
    failures, lines = [], []
    track = Track(load_toml("tracks", args.track), args.bays, args.per_bay, args.beam_theory)
    vehicle = Vehicle(load_toml("vehicles", args.vehicle))
    for theory in ("euler", "timoshenko"):
        element = Track(load_toml("tracks", args.track), 8, args.per_bay, theory)
        quad = element.element_stiffness_by_quadrature()
        error = np.max(np.abs(quad - element.ke)) / np.max(np.abs(element.ke))
        lines.append(f"{theory} element (phi = {element.phi:.2f}): stiffness from the shape "
                     f"functions against the closed form, max relative error {error:.1e}")
        if error > 1e-6:
            failures.append(f"{theory} element shapes do not give its stiffness ({error:.1e})")
    # Hetenyi/Zimmermann is an Euler beam on a smeared foundation: checked on the Euler rail;
    # the Timoshenko rail's extra (shear) deflection is reported.
    k, beta = track.smeared()
    load = vehicle.weight.sum() / 4
    w0 = load * beta / (2 * k)
    for theory in ("euler", "timoshenko"):
        model = Track(load_toml("tracks", args.track), args.bays, args.per_bay, theory)
        lu = spla.splu(model.K)
        mid = round(0.5 * model.length_m / model.spacing) * model.spacing
        for name, x in (("over a sleeper", mid), ("mid-bay", mid + 0.5 * model.spacing)):
            values, dofs = model.shapes(np.array([x]))
            f = np.zeros(model.n)
            f[dofs[0]] = load * values[0]
            w = values[0] @ lu.solve(f)[dofs[0]]
            error = w / w0 - 1
            lines.append(f"{theory} static deflection {name} under {load / 1e3:.1f} kN: "
                         f"{1e3 * w:.4f} mm; Hetenyi/Zimmermann w0 = P beta/(2k) = "
                         f"{1e3 * w0:.4f} mm ({100 * error:+.2f} %)")
            if theory == "euler" and abs(error) > 0.03:
                failures.append(f"static deflection {name} off by {100 * error:.2f} % (> 3 %)")
    # Static wheel load in the contact at rest, and the ballast forces summing to it.
    vlen = vehicle.offsets_m[-1]
    x = mid + 0.3 - vehicle.offsets_m + 0.5 * vlen
    u, z, p = static_state(track, vehicle, x, np.zeros(4))
    expected = vehicle.weight.sum() / 4
    err = np.max(np.abs(p / expected - 1))
    ballast = track.kb * u[track.sleeper_dof]
    balance = ballast.sum() / p.sum() - 1
    lines.append(f"static contact forces {np.round(p / 1e3, 4).tolist()} kN, vehicle weight / 8 "
                 f"= {expected / 1e3:.4f} kN (max error {err:.1e}); ballast sum / wheel sum - 1 "
                 f"= {balance:.1e}")
    if err > 1e-6:
        failures.append(f"static wheel load error {err:.2e}")
    if abs(balance) > 1e-6:
        failures.append(f"ballast forces do not balance the wheel loads ({balance:.2e})")
    # The time loop starts in equilibrium: at a crawl on flat track the contact force stays.
    crawl = argparse.Namespace(**vars(args))
    crawl.speed_kmh, crawl.dt_s, crawl.angle_mrad = 3.6e-6, 1e-4, 0.0
    crawl.travel_m = 200 * 1e-6 * crawl.dt_s
    result = run_pass(crawl, track, vehicle)
    drift = max(abs(max(result["peak_wheel_force_kn"]) / (expected / 1e3) - 1),
                abs(min(result["min_wheel_force_kn"]) / (expected / 1e3) - 1))
    lines.append(f"crawl at 1 um/s for {result['steps']} steps: contact force within "
                 f"{drift:.1e} of static")
    if drift > 1e-6:
        failures.append(f"the time loop drifts from the static state ({drift:.2e})")
    print("\n".join(lines))
    if failures:
        print("FAILED: " + "; ".join(failures))
        sys.exit(1)
    print("all checks passed")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--vehicle", default="hunt-freight-25t")
    parser.add_argument("--track", default="hunt-standard")
    parser.add_argument("--speed-kmh", type=float, default=96.56)
    parser.add_argument("--dt-s", type=float, default=25e-6)
    parser.add_argument("--angle-mrad", type=float, default=10.0, help="dipped-weld angle")
    parser.add_argument("--weld-length-m", type=float, default=4.5)
    parser.add_argument("--weld-at-m", type=float, default=25.0,
                        help="weld position in trackdet's geometry coordinate")
    parser.add_argument("--start-x-m", type=float, default=9.9,
                        help="front axle's start in trackdet's geometry coordinate")
    parser.add_argument("--travel-m", type=float, default=35.1)
    parser.add_argument("--bays", type=int, default=108, help="rail length in sleeper bays")
    parser.add_argument("--per-bay", type=int, default=5, help="elements per sleeper bay")
    parser.add_argument("--beam-theory", choices=["timoshenko", "euler"], default="timoshenko",
                        help="rail theory (trackdet's --beam-theory)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--history", help="write t_s, x_m, wheel1_kn.. to this CSV")
    parser.add_argument("--check", action="store_true", help="closed-form self-checks")
    args = parser.parse_args()
    if args.check:
        check(args)
        return
    if not (args.dt_s > 0 and args.speed_kmh > 0 and args.per_bay >= 1 and args.bays >= 8):
        raise SystemExit("fe_peer: --dt-s, --speed-kmh must be positive, --per-bay >= 1, "
                         "--bays >= 8")
    t0 = time.process_time()
    track = Track(load_toml("tracks", args.track), args.bays, args.per_bay, args.beam_theory)
    vehicle = Vehicle(load_toml("vehicles", args.vehicle))
    assembly = time.process_time() - t0
    result = run_pass(args, track, vehicle, report_histories=args.history is not None)
    result["cpu_setup_s"] += assembly
    history = result.pop("history")
    if args.history:
        with open(args.history, "w") as f:
            f.write("t_s,x_m," + ",".join(f"wheel{j + 1}_kn" for j in range(4)) + "\n")
            for row in history:
                f.write(f"{row[0]:.9g},{row[1]:.6f}," +
                        ",".join(f"{w / 1e3:.6f}" for w in row[2:]) + "\n")
    if args.json:
        print(json.dumps(result))
        return
    print(f"{result['model']}\n{result['dof']} DOF, element {result['element_length_m']:.3f} m, "
          f"rail {result['rail_length_m']:.1f} m, dt {args.dt_s:g} s, {result['steps']} steps, "
          f"{result['newton_iterations_per_step']:.2f} Newton iterations per step")
    print("peak wheel force (kN): " + ", ".join(f"{w:.2f}" for w in result["peak_wheel_force_kn"]))
    print("min wheel force (kN): " + ", ".join(f"{w:.2f}" for w in result["min_wheel_force_kn"]))
    print(f"peak ballast force per rail seat {result['peak_ballast_force_kn']:.2f} kN at "
          f"x = {result['peak_ballast_sleeper_x_m']:.1f} m")
    print(f"CPU: set-up {result['cpu_setup_s']:.3f} s, time loop {result['cpu_loop_s']:.3f} s "
          f"({result['cpu_loop_per_step_us']:.1f} us per step)")


if __name__ == "__main__":
    try:
        main()
    except KeyError as e:
        # A track or vehicle file without a key the model needs.
        sys.exit(f"fe_peer: a track or vehicle file lacks the key {e} (see data/tracks, data/vehicles)")
