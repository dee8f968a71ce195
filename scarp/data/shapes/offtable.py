"""Generators of the off-table categories: plane, car, chair, watercraft.

Each ``generate(rng)`` returns ``(parts, params, front)`` in a frame with
+z up, +x front and the mirror plane y = 0; ``front`` is a (3,) landmark at
the front (nose, hood, seat edge, bow).
"""

from __future__ import annotations

import numpy as np

from scarp.data.shapes.build import box, loft, rod, rotation_y, superellipse, tube, wheel


def wing(rng_span: float, root_chord: float, taper: float, sweep: float, dihedral: float, thickness: float,
         origin: np.ndarray, *, vertical: bool = False, half: bool = False, stations: int = 9):
    """A wing lofted from tip to tip (or root to tip when ``half``), in the x-y plane unless ``vertical``."""
    span = np.linspace(0 if half else -1, 1, stations)
    section = superellipse(14, 0.5, 0.5 * thickness, 2.0)
    rings = []
    for s in span:
        chord = root_chord * (1 - (1 - taper) * abs(s))
        lead = origin[0] - abs(s) * rng_span / 2 * np.tan(sweep)
        x = lead - chord / 2 + section[:, 0] * chord
        lateral = np.full(len(section), s * rng_span / 2)
        lift = origin[2] + section[:, 1] * chord + abs(s) * rng_span / 2 * np.tan(dihedral)
        if vertical:
            rings.append(np.stack([x, origin[1] + section[:, 1] * chord, np.full(len(x), origin[2] + s * rng_span)], 1))
        else:
            rings.append(np.stack([x, origin[1] + lateral, lift], 1))
    return loft(np.array(rings))


def fuselage(radius: float, nose: float, tail: float, upsweep: float, squash: float):
    """A fuselage of unit length along x: ``nose`` and ``tail`` are the lengths that taper, ``upsweep`` lifts the tail."""
    rings = []
    for xi in np.linspace(-0.5, 0.5, 26):
        u = (xi + 0.5)
        scale = min(1.0, (u / tail) ** 0.6 if u < tail else 1.0, ((0.5 - xi) / nose) ** 0.5 if xi > 0.5 - nose else 1)
        scale = max(scale, 0.08)
        lift = upsweep * max(0.0, 1 - u / tail)
        ring = superellipse(16, radius * scale, radius * scale * squash, 2.2)
        rings.append(np.stack([np.full(16, xi), ring[:, 0], ring[:, 1] + lift], 1))
    return loft(np.array(rings))


def plane(rng: np.random.Generator):
    radius = rng.uniform(0.035, 0.09)
    nose, tail = rng.uniform(0.06, 0.2), rng.uniform(0.18, 0.35)
    upsweep = rng.uniform(0.0, 1.0) * radius
    squash = rng.uniform(0.9, 1.25)
    parts = [fuselage(radius, nose, tail, upsweep, squash)]
    span = rng.uniform(0.6, 1.3)
    chord = rng.uniform(0.1, 0.24)
    taper = rng.uniform(0.25, 0.7)
    sweep = np.radians(rng.uniform(0, 38))
    dihedral = np.radians(rng.uniform(-4, 8))
    wing_x = rng.uniform(-0.1, 0.12)
    wing_z = rng.choice([-0.6, 0.0, 0.7]) * radius
    parts.append(wing(span, chord, taper, sweep, dihedral, 0.12, np.array([wing_x, 0.0, wing_z])))
    t_tail = rng.random() < 0.3
    fin_height = rng.uniform(0.08, 0.2)
    fin_chord = rng.uniform(0.08, 0.18)
    tail_x = -0.5 + fin_chord * 0.6
    parts.append(wing(fin_height, fin_chord, rng.uniform(0.4, 0.8), np.radians(rng.uniform(20, 45)), 0.0, 0.1,
                      np.array([tail_x, 0.0, upsweep + radius * 0.5]), vertical=True, half=True, stations=5))
    tail_z = upsweep + radius * 0.5 + (fin_height if t_tail else 0.0)
    parts.append(wing(span * rng.uniform(0.25, 0.45), fin_chord * 0.9, 0.6, sweep * 0.8, dihedral * 0.5, 0.1,
                      np.array([tail_x - fin_chord * (0.3 if t_tail else 0.0), 0.0, tail_z]), stations=5))
    engines = int(rng.choice([0, 2, 2, 4]))
    nacelle = rng.uniform(0.02, 0.045)
    for k in range(engines):
        side = (k // 2 + 1) * (span / 2) * (0.35 if engines == 2 else 0.28)
        side *= -1 if k % 2 else 1
        x0 = wing_x + chord * 0.4 - abs(side) * np.tan(sweep)
        z0 = wing_z - nacelle * 1.3 + abs(side) * np.tan(dihedral)
        parts.append(rod((x0 + 0.1, side, z0), (x0 - 0.08, side, z0), nacelle, 14))
    params = dict(radius=radius, nose=nose, tail=tail, upsweep=upsweep, squash=squash, span=span, chord=chord,
                  taper=taper, sweep=float(sweep), dihedral=float(dihedral), wing_x=wing_x, wing_z=float(wing_z),
                  t_tail=t_tail, fin_height=fin_height, fin_chord=fin_chord, engines=engines, nacelle=nacelle)
    return parts, params, np.array([0.5, 0.0, 0.0])


def car(rng: np.random.Generator):
    width = rng.uniform(0.36, 0.5)
    body_top = rng.uniform(0.17, 0.3)
    clearance = rng.uniform(0.03, 0.09)
    wheel_radius = rng.uniform(0.065, 0.11)
    style = str(rng.choice(["sedan", "hatchback", "suv", "pickup", "coupe"]))
    roof = rng.uniform(0.1, 0.2) + (0.07 if style == "suv" else 0.0)
    hood = rng.uniform(0.18, 0.32)
    cabin_front = 0.5 - hood
    cabin_back = {"sedan": -0.25, "coupe": -0.2, "hatchback": -0.45, "suv": -0.47, "pickup": -0.05}[style]
    cabin_back += rng.uniform(-0.04, 0.04)
    roundness = rng.uniform(3.0, 6.0)
    x = np.linspace(-0.5, 0.5, 24)
    rings = []
    for xi in x:
        end = min(1.0, (0.5 - abs(xi)) / 0.06) ** 0.4
        low, high = clearance + 0.02 * (1 - end), body_top - (0.03 if xi > cabin_front else 0.0) * (xi - cabin_front) / hood
        ring = superellipse(16, width / 2 * (0.85 + 0.15 * end), (high - low) / 2, roundness)
        rings.append(np.stack([np.full(16, xi), ring[:, 0], ring[:, 1] + (high + low) / 2], 1))
    parts = [loft(np.array(rings))]
    rake_front, rake_back = rng.uniform(0.25, 0.55), rng.uniform(0.15, 0.6)
    greenhouse = rng.uniform(0.72, 0.88)
    xs = np.linspace(cabin_back, cabin_front, 12)
    length = cabin_front - cabin_back
    rings = []
    for xi in xs:
        u = (xi - cabin_back) / length
        h = roof * min(1.0, u / max(rake_back * 0.5, 1e-3), (1 - u) / max(rake_front * 0.5, 1e-3))
        h = max(h, 0.01)
        ring = superellipse(16, width / 2 * greenhouse, h / 2 + 0.01, 3.0)
        rings.append(np.stack([np.full(16, xi), ring[:, 0], ring[:, 1] + body_top + h / 2 - 0.01], 1))
    parts.append(loft(np.array(rings)))
    wheelbase = rng.uniform(0.55, 0.7)
    tyre = rng.uniform(0.05, 0.09)
    for sx in (-1, 1):
        for sy in (-1, 1):
            parts.append(wheel((sx * wheelbase / 2, sy * (width / 2 - tyre * 0.3), wheel_radius), wheel_radius, tyre))
    spoiler = rng.random() < 0.15
    if spoiler:
        parts.append(box((0.05, width * 0.9, 0.01), (-0.47, 0, body_top + 0.04)))
    params = dict(style=style, width=width, body_top=body_top, clearance=clearance, wheel_radius=wheel_radius,
                  roof=roof, hood=hood, cabin_back=cabin_back, greenhouse=greenhouse, roundness=roundness, rake_front=rake_front,
                  rake_back=rake_back, wheelbase=wheelbase, tyre=tyre, spoiler=spoiler)
    return parts, params, np.array([0.5, 0.0, body_top * 0.8])


def chair(rng: np.random.Generator):
    depth = rng.uniform(0.8, 1.15)
    seat_height = rng.uniform(0.8, 1.25)
    seat = rng.uniform(0.04, 0.14)
    back_height = rng.uniform(0.6, 1.4)
    tilt = np.radians(rng.uniform(0, 20))
    legs = str(rng.choice(["four", "four", "pedestal", "sled"]))
    back = str(rng.choice(["panel", "slats", "frame"]))
    arms = rng.random() < 0.35
    leg = rng.uniform(0.03, 0.08)
    splay = rng.uniform(0.0, 0.12)
    parts = [box((depth, 1.0, seat), (0, 0, seat_height - seat / 2))]
    if legs == "four":
        round_legs = rng.random() < 0.5
        for sx in (-1, 1):
            for sy in (-1, 1):
                top = np.array([sx * (depth / 2 - leg), sy * (0.5 - leg), seat_height - seat])
                foot = top + np.array([sx * splay, sy * splay, -(seat_height - seat)])
                parts.append(rod(top, foot, leg / (1.6 if round_legs else 1.2), 8 if round_legs else 4))
    elif legs == "pedestal":
        parts.append(rod((0, 0, seat_height - seat), (0, 0, 0.12), leg * 1.2, 12))
        for k in range(5):
            angle = 2 * np.pi * k / 5
            parts.append(rod((0, 0, 0.1), (0.5 * np.cos(angle), 0.5 * np.sin(angle), 0.05), leg, 6))
    else:
        for sy in (-1, 1):
            path = np.array([[depth / 2, sy * 0.45, seat_height - seat], [depth / 2 + splay, sy * 0.45, 0.02],
                             [-depth / 2 - splay, sy * 0.45, 0.02], [-depth / 2, sy * 0.45, seat_height - seat]])
            parts.append(tube(path, leg * 0.5, 8))
    pivot = np.array([-depth / 2 + 0.03, 0.0, seat_height])
    lean = rotation_y(-tilt)
    panel = rng.uniform(0.03, 0.08)
    if back == "panel":
        parts.append(box((panel, 1.0, back_height), pivot + lean @ np.array([0, 0, back_height / 2]), rotation=lean))
    else:
        for sy in (-1, 1):
            parts.append(box((panel, 0.08, back_height), pivot + lean @ np.array([0, sy * 0.46, back_height / 2]),
                             rotation=lean))
        parts.append(box((panel, 1.0, 0.12), pivot + lean @ np.array([0, 0, back_height - 0.06]), rotation=lean))
        if back == "slats":
            count = int(rng.integers(2, 6))
            for y in np.linspace(-0.35, 0.35, count):
                parts.append(box((panel * 0.7, 0.06, back_height * 0.8),
                                 pivot + lean @ np.array([0, y, back_height * 0.45]), rotation=lean))
    arm_height = rng.uniform(0.18, 0.32)
    if arms:
        for sy in (-1, 1):
            parts.append(box((depth * 0.85, 0.07, 0.05), (-depth * 0.05, sy * 0.5, seat_height + arm_height)))
            parts.append(rod((depth * 0.3, sy * 0.5, seat_height), (depth * 0.3, sy * 0.5, seat_height + arm_height),
                             0.025, 8))
    params = dict(depth=depth, seat_height=seat_height, seat=seat, back_height=back_height, tilt=float(tilt),
                  legs=legs, back=back, arms=arms, leg=leg, splay=splay, panel=panel, arm_height=arm_height)
    return parts, params, np.array([depth / 2, 0.0, seat_height])


def hull(beam: float, depth: float, transom: float, bow_shape: float, deadrise: float, sheer: float,
         freeboard: float):
    """A closed hull of unit length along x, bow at +x, keel ``depth`` below and deck ``freeboard`` above z = 0."""
    rings = []
    angle = np.linspace(0, np.pi, 15)
    for xi in np.linspace(-0.5, 0.5, 26):
        u = xi + 0.5
        half = beam / 2 * max(0.02, min(1.0, transom + (1 - transom) * u / 0.3, ((0.5 - xi) / 0.45) ** bow_shape))
        keel = depth * max(0.1, min(1.0, ((0.5 - xi) / 0.3) ** 0.5))
        deck = freeboard + sheer * u ** 2
        y = half * np.sign(np.cos(angle)) * np.abs(np.cos(angle)) ** (2 / deadrise)
        z = -keel * np.abs(np.sin(angle)) ** (2 / deadrise)
        ring = np.stack([np.full(15, xi), y, z], 1)
        top = np.stack([np.full(5, xi), np.linspace(-half, half, 7)[1:-1], np.full(5, deck)], 1)
        ring[0, 2] = ring[-1, 2] = deck
        rings.append(np.vstack([ring, top]))
    return loft(np.array(rings))


def watercraft(rng: np.random.Generator):
    beam = rng.uniform(0.16, 0.4)
    depth = rng.uniform(0.06, 0.16)
    transom = rng.uniform(0.5, 0.95)
    bow_shape = rng.uniform(0.4, 1.2)
    deadrise = rng.uniform(1.2, 3.5)
    sheer = rng.uniform(0.0, 0.08)
    style = str(rng.choice(["motorboat", "sailboat", "ship", "rowboat"]))
    freeboard = depth * (rng.uniform(0.8, 1.6) if style == "ship" else rng.uniform(0.3, 0.7))
    parts = [hull(beam, depth, transom, bow_shape, deadrise, sheer, freeboard)]
    cabin_length = rng.uniform(0.15, 0.35)
    cabin_x = rng.uniform(-0.25, 0.05)
    if style in ("motorboat", "sailboat"):
        height = rng.uniform(0.04, 0.1)
        parts.append(box((cabin_length, beam * 0.6, height), (cabin_x, 0, freeboard + height / 2)))
    if style == "sailboat":
        mast = rng.uniform(0.35, 0.8)
        parts.append(rod((cabin_x + 0.15, 0, freeboard), (cabin_x + 0.15, 0, freeboard + mast), 0.008, 8))
        if rng.random() < 0.7:
            parts.append(box((mast * 0.45, 0.006, mast * 0.8), (cabin_x - 0.05, 0, freeboard + mast * 0.5)))
    if style == "ship":
        levels = int(rng.integers(1, 4))
        for level in range(levels):
            size = cabin_length * (1 - 0.25 * level) + 0.15
            height = rng.uniform(0.03, 0.06)
            parts.append(box((size, beam * (0.8 - 0.1 * level), height),
                             (cabin_x, 0, freeboard + height / 2 + 0.05 * level)))
        for k in range(int(rng.integers(0, 3))):
            parts.append(rod((cabin_x - 0.05 * k, 0, freeboard), (cabin_x - 0.05 * k, 0, freeboard + 0.1 + 0.05 * levels),
                             0.02, 12))
    if style == "rowboat" and rng.random() < 0.5:
        for end in (-0.49, 0.49):
            parts.append(rod((end, 0, freeboard), (end * 1.04, 0, freeboard + rng.uniform(0.05, 0.15)), 0.012, 6))
    params = dict(style=style, beam=beam, depth=depth, transom=transom, bow_shape=bow_shape, deadrise=deadrise,
                  sheer=sheer, freeboard=freeboard, cabin_length=cabin_length, cabin_x=cabin_x)
    return parts, params, np.array([0.5, 0.0, freeboard + sheer])
