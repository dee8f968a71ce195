"""Families of the ``wide``, ``wide2`` and ``wide3`` recipes: real shapes that the base generators do
not reach.

Each ``generate(rng)`` returns ``(parts, params, front)`` like the base
generators (+z up, +x front, mirror plane y = 0). ``make_shape(...,
families="wide")`` draws half of a category's shapes from :data:`FAMILIES`,
``families="wide2"`` from :data:`FAMILIES2` and ``families="wide3"`` from
:data:`FAMILIES3` (a recipe's categories without one are base shapes
throughout).
"""

from __future__ import annotations

import numpy as np

from scarp.data.shapes.build import box, lathe, loft, rod, rotation_y, shell_profile, superellipse, tube, wheel
from scarp.data.shapes.offtable import fuselage, hull, wing
from scarp.data.shapes.tabletop import basket, bottle, bowl, can, mug


def square_mug(rng: np.random.Generator):
    """Mugs with a thick or a square handle."""
    return mug(rng, thickness=(0.08, 0.16), squareness=(4.0, 10.0))


def plate(outline: np.ndarray, thickness: float):
    """A flat plate of a convex (K, 2) ``outline`` in the x-z plane, ``thickness`` along y."""
    outline = np.asarray(outline, dtype=np.float64)
    rings = [np.stack([outline[:, 0], np.full(len(outline), y), outline[:, 1]], 1) for y in (-thickness / 2, thickness / 2)]
    return loft(np.array(rings))


def _rings_z(z: np.ndarray, half_x: np.ndarray, half_y: np.ndarray, exponent: float, m: int = 32) -> np.ndarray:
    """(len(z), m, 3) superellipse rings stacked along z."""
    return np.array([np.column_stack([superellipse(m, a, b, exponent), np.full(m, zi)])
                     for zi, a, b in zip(z, half_x, half_y)])


def flat_bottle(rng: np.random.Generator):
    """Bottles of oval or rounded-rectangle section with a shoulder and a pump, flip cap or screw cap."""
    body = rng.uniform(1.2, 3.0)
    ratio = rng.uniform(0.35, 0.8)
    exponent = rng.uniform(2.0, 4.0)
    shoulder = rng.uniform(0.15, 0.9)
    neck = rng.uniform(0.15, 0.35)
    neck_height = rng.uniform(0.1, 0.5)
    top = str(rng.choice(["pump", "flip", "screw"]))
    t = np.linspace(0, 1, 14)
    z = np.concatenate([[0.0], 0.04 + (body - 0.04) * t, body + shoulder * t[1:], body + shoulder + neck_height * t[1:]])
    a = np.concatenate([[0.95], np.ones(14), 1 - (1 - neck) * t[1:] ** 1.5, np.full(13, neck)])
    # The section turns round on the way up the shoulder.
    b = np.concatenate([[0.95 * ratio], np.full(14, ratio), ratio + (neck - ratio) * t[1:] ** 1.5, np.full(13, neck)])
    parts = [loft(_rings_z(z, a, b, exponent))]
    cap_top = z[-1]
    if top == "pump":
        collar = rng.uniform(0.15, 0.3)
        stem = rng.uniform(0.2, 0.6)
        parts.append(rod((0, 0, cap_top), (0, 0, cap_top + collar), neck * 1.2, 16))
        parts.append(rod((0, 0, cap_top + collar), (0, 0, cap_top + collar + stem), neck * 0.35, 12))
        head = cap_top + collar + stem
        parts.append(box((neck * 2.2, neck * 1.2, 0.18), (neck * 0.4, 0, head)))
        parts.append(rod((neck * 0.8, 0, head), (neck * 0.8 + rng.uniform(0.3, 0.6), 0, head - 0.03), 0.05, 8))
    elif top == "flip":
        height = rng.uniform(0.2, 0.45)
        parts.append(loft(_rings_z(np.array([cap_top, cap_top + height]), np.full(2, neck * 1.3),
                                   np.full(2, min(neck * 1.3, ratio)), 3.0)))
        parts.append(box((neck * 0.6, neck * 0.8, 0.06), (neck * 1.2, 0, cap_top + height * 0.8)))
    else:
        parts.append(rod((0, 0, cap_top), (0, 0, cap_top + rng.uniform(0.15, 0.5)), neck * 1.25, 24))
    params = dict(body=body, ratio=ratio, exponent=exponent, shoulder=shoulder, neck=neck,
                  neck_height=neck_height, top=top)
    return parts, params, np.array([1.0, 0.0, body / 2])


def wide_bowl(rng: np.random.Generator):
    """Ramekins (straight thick walls), bowls on a tall foot, and bowls with one or two handles."""
    kind = str(rng.choice(["ramekin", "footed", "handled"]))
    wall = rng.uniform(0.04, 0.12) if kind == "ramekin" else rng.uniform(0.02, 0.06)
    height = rng.uniform(0.45, 0.9) if kind == "ramekin" else rng.uniform(0.3, 0.6)
    base = rng.uniform(0.85, 0.97) if kind == "ramekin" else rng.uniform(0.3, 0.6)
    foot = rng.uniform(0.12, 0.35) if kind == "footed" else 0.0
    foot_radius = rng.uniform(0.3, 0.55)
    t = np.linspace(0, 1, 16)
    curve = t if kind == "ramekin" else t ** rng.uniform(0.35, 0.8)
    outer = [(0.0, 0.0)]
    if foot:
        outer += [(foot_radius, 0.0), (foot_radius * 0.5, foot * 0.5), (base * 0.6, foot)]
    outer += list(zip(base + (1 - base) * curve, foot + (height - foot) * t))
    parts = [lathe(shell_profile(np.array(outer), wall), sections=48)]
    handles = 0
    if kind == "handled":
        handles = int(rng.integers(1, 3))
        lug = rng.random() < 0.5
        reach = rng.uniform(0.15, 0.35)
        for sign in (1, -1)[:handles]:
            if lug:
                parts.append(box((reach + 0.1, rng.uniform(0.25, 0.5), 0.05), (sign * (1 + reach / 2 - 0.05), 0, height - 0.03)))
            else:
                angle = np.linspace(-np.pi / 2, np.pi / 2, 11)
                path = np.stack([sign * (0.97 + reach * np.cos(angle)), np.zeros(11),
                                 height * (0.65 + 0.25 * np.sin(angle))], 1)
                parts.append(tube(path, rng.uniform(0.025, 0.05), sections=8))
    params = dict(kind=kind, wall=wall, height=height, base=base, foot=foot, handles=handles)
    return parts, params, np.array([1.0, 0.0, height])


def tin(rng: np.random.Generator):
    """Rectangular and oval tins with a lid band."""
    height = rng.uniform(0.3, 2.2)
    ratio = rng.uniform(0.45, 1.0)
    exponent = rng.uniform(2.0, 2.5) if rng.random() < 0.3 else rng.uniform(4.0, 12.0)
    lid = rng.uniform(0.1, 0.35) * min(height, 1.0) if rng.random() < 0.7 else 0.0
    z = np.array([0.0, 0.03, height - lid, height - lid, height - 0.02, height])
    grow = np.array([0.97, 1.0, 1.0, 1.03 if lid else 1.0, 1.03 if lid else 1.0, 1.0 if lid else 0.97])
    parts = [loft(_rings_z(z, grow, grow * ratio, exponent))]
    params = dict(height=height, ratio=ratio, exponent=exponent, lid=lid)
    return parts, params, np.array([1.0, 0.0, height / 2])


def armchair(rng: np.random.Generator):
    """Upholstered armchairs: a cushion on a block base, a thick back and solid arms."""
    depth = rng.uniform(0.85, 1.25)
    arm = rng.uniform(0.1, 0.3)
    seat_height = rng.uniform(0.6, 1.0)
    cushion = rng.uniform(0.1, 0.25)
    legs = rng.uniform(0.0, 0.25) if rng.random() < 0.6 else 0.0
    back = rng.uniform(0.12, 0.3)
    back_height = rng.uniform(0.5, 1.2)
    tilt = np.radians(rng.uniform(0, 15))
    arm_height = rng.uniform(0.15, 0.45)
    width = 1.0 + 2 * arm
    base_height = seat_height - cushion - legs
    parts = [box((depth, width, base_height), (0, 0, legs + base_height / 2)),
             box((depth - back, 1.0, cushion), (back / 2, 0, seat_height - cushion / 2))]
    for sy in (-1, 1):
        parts.append(box((depth, arm, seat_height - legs + arm_height - base_height),
                         (0, sy * (0.5 + arm / 2), legs + base_height + (seat_height - legs + arm_height - base_height) / 2)))
        if legs > 0.02:
            for sx in (-1, 1):
                parts.append(rod((sx * (depth / 2 - 0.05), sy * (width / 2 - 0.05), legs),
                                 (sx * (depth / 2 - 0.05), sy * (width / 2 - 0.05), 0.0), 0.03, 8))
    pivot = np.array([-depth / 2 + back / 2, 0.0, seat_height - cushion])
    lean = rotation_y(-tilt)
    parts.append(box((back, width, back_height + cushion), pivot + lean @ np.array([0, 0, (back_height + cushion) / 2]),
                     rotation=lean))
    params = dict(depth=depth, arm=arm, seat_height=seat_height, cushion=cushion, legs=legs,
                  back=back, back_height=back_height, tilt=float(tilt), arm_height=arm_height)
    return parts, params, np.array([depth / 2, 0.0, seat_height])


def office_chair(rng: np.random.Generator):
    """Office chairs: a five-star base on casters, a gas column, a rounded seat and back, arms on posts."""
    reach = rng.uniform(0.4, 0.6)
    seat_height = rng.uniform(0.8, 1.2)
    depth = rng.uniform(0.8, 1.05)
    seat = rng.uniform(0.08, 0.16)
    back_width = rng.uniform(0.7, 1.0)
    back_height = rng.uniform(0.6, 1.3)
    back_bottom = rng.uniform(0.1, 0.3)
    tilt = np.radians(rng.uniform(5, 20))
    arms = rng.random() < 0.7
    column = rng.uniform(0.035, 0.06)
    parts = []
    for k in range(5):
        angle = 2 * np.pi * k / 5
        end = np.array([reach * np.cos(angle), reach * np.sin(angle), 0.07])
        parts.append(rod((0, 0, 0.1), end, 0.035, 6))
        parts.append(wheel(end - (0, 0, 0.035), 0.035, 0.04, 10))
    parts.append(rod((0, 0, 0.08), (0, 0, seat_height - seat), column, 12))
    rings = [np.column_stack([np.full(16, x), superellipse(16, 0.5, seat / 2, 4.0) + (0, seat_height - seat / 2)])
             for x in np.linspace(-depth / 2, depth / 2, 6)]
    parts.append(loft(np.array(rings)))
    lean = rotation_y(-tilt)
    pivot = np.array([-depth / 2, 0.0, seat_height + back_bottom])
    parts.append(rod((-depth / 2 + 0.1, 0, seat_height - seat), pivot + (0, 0, back_height * 0.2), 0.03, 8))
    panel = np.array([np.column_stack([np.full(16, x), superellipse(16, back_width / 2, back_height / 2, 3.0)])
                      for x in (-0.03, 0.03)])
    panel[..., 2] += back_height / 2
    parts.append(loft(pivot + panel @ lean.T))
    if rng.random() < 0.3:
        parts.append(box((0.05, back_width * 0.5, 0.15), pivot + lean @ np.array([0, 0, back_height + 0.12]), rotation=lean))
    arm_height = rng.uniform(0.18, 0.3)
    if arms:
        for sy in (-1, 1):
            parts.append(rod((-0.05, sy * 0.45, seat_height), (-0.05, sy * 0.45, seat_height + arm_height), 0.025, 8))
            parts.append(box((depth * 0.45, 0.08, 0.04), (0.0, sy * 0.45, seat_height + arm_height)))
    params = dict(reach=reach, seat_height=seat_height, depth=depth, seat=seat,
                  back_width=back_width, back_height=back_height, back_bottom=back_bottom, tilt=float(tilt), arms=arms)
    return parts, params, np.array([depth / 2, 0.0, seat_height])


def _drawn_hull(rng: np.random.Generator, beam, depth, freeboard, transom, bow_shape, deadrise, sheer):
    """A :func:`~scarp.data.shapes.offtable.hull` whose parameters are drawn uniformly from the given
    (low, high) ranges, in this order (``freeboard`` as a multiple of the depth); returns the hull,
    beam, depth and freeboard."""
    beam, depth = rng.uniform(*beam), rng.uniform(*depth)
    freeboard = depth * rng.uniform(*freeboard)
    shape = hull(beam, depth, rng.uniform(*transom), rng.uniform(*bow_shape), rng.uniform(*deadrise),
                 rng.uniform(*sheer), freeboard)
    return shape, beam, depth, freeboard


def sailing_ship(rng: np.random.Generator):
    """Sailing ships and yachts: a deep hull, one to three masts with square or fore-and-aft sails."""
    shape, beam, depth, freeboard = _drawn_hull(
        rng, (0.14, 0.3), (0.07, 0.16), (0.4, 1.1), (0.4, 0.9), (0.5, 1.2), (1.5, 3.0), (0.0, 0.06))
    parts = [shape]
    masts = int(rng.integers(1, 4))
    rig = str(rng.choice(["square", "fore-and-aft"]))
    height = rng.uniform(0.4, 0.85)
    spots = np.linspace(0.15, -0.25, masts) if masts > 1 else np.array([rng.uniform(-0.05, 0.15)])
    for k, x in enumerate(spots):
        tall = height * (1.0 if k == masts // 2 else rng.uniform(0.7, 0.95))
        parts.append(rod((x, 0, freeboard), (x, 0, freeboard + tall), 0.01, 8))
        if rig == "square":
            yards = int(rng.integers(2, 4))
            width = rng.uniform(0.15, 0.35)
            for j in range(yards):
                low, high = freeboard + tall * (0.2 + 0.75 * j / yards), freeboard + tall * (0.2 + 0.75 * (j + 1) / yards)
                parts.append(box((0.006, width * (1 - 0.2 * j), (high - low) * 0.9), (x, 0, (low + high) / 2)))
        else:
            boom = rng.uniform(0.2, 0.4)
            parts.append(plate(np.array([[x - 0.01, freeboard + 0.04], [x - 0.01, freeboard + tall * 0.95],
                                         [x - boom, freeboard + 0.04]]), 0.006))
    if rng.random() < 0.7:
        parts.append(rod((0.48, 0, freeboard + 0.02), (0.62, 0, freeboard + 0.08), 0.008, 6))
    if rng.random() < 0.5:
        parts.append(box((rng.uniform(0.1, 0.2), beam * 0.8, rng.uniform(0.03, 0.07)), (-0.38, 0, freeboard + 0.02)))
    params = dict(beam=beam, depth=depth, freeboard=freeboard, masts=masts, rig=rig,
                  height=height)
    return parts, params, np.array([0.5, 0.0, freeboard])


def cabin_cruiser(rng: np.random.Generator):
    """Motor yachts and cruisers: a wide hull with a long raked cabin, a flybridge or an arch."""
    shape, beam, depth, freeboard = _drawn_hull(
        rng, (0.25, 0.42), (0.07, 0.14), (0.6, 1.3), (0.7, 0.95), (0.5, 1.0), (1.5, 3.0), (0.0, 0.05))
    parts = [shape]
    length = rng.uniform(0.3, 0.6)
    back = rng.uniform(-0.4, -0.15)
    height = rng.uniform(0.07, 0.16)
    width = beam * rng.uniform(0.6, 0.9)
    rake = rng.uniform(0.3, 0.6)
    rings = []
    for u in np.linspace(0, 1, 8):
        h = height * min(1.0, (1 - u) / rake + 0.2)
        ring = superellipse(16, width / 2, h / 2, 4.0)
        rings.append(np.column_stack([np.full(16, back + length * u), ring[:, 0], ring[:, 1] + freeboard + h / 2]))
    parts.append(loft(np.array(rings)))
    top = str(rng.choice(["none", "flybridge", "arch"]))
    if top == "flybridge":
        parts.append(box((length * 0.4, width * 0.8, height * 0.5), (back + length * 0.3, 0, freeboard + height * 1.25)))
    elif top == "arch":
        for sy in (-1, 1):
            parts.append(rod((back + 0.02, sy * width / 2, freeboard), (back + 0.05, 0, freeboard + height * 2), 0.012, 8))
    params = dict(beam=beam, depth=depth, freeboard=freeboard, length=length, back=back,
                  height=height, rake=rake, top=top)
    return parts, params, np.array([0.5, 0.0, freeboard])


def jet(rng: np.random.Generator):
    """Fighters and business jets: delta wings or wings swept 35-55 degrees."""
    radius = rng.uniform(0.035, 0.08)
    parts = [fuselage(radius, rng.uniform(0.15, 0.3), rng.uniform(0.05, 0.2), 0.0, rng.uniform(0.9, 1.2))]
    delta = rng.random() < 0.5
    if delta:
        span, chord, taper = rng.uniform(0.45, 0.85), rng.uniform(0.35, 0.6), rng.uniform(0.02, 0.2)
        sweep = np.radians(rng.uniform(45, 65))
    else:
        span, chord, taper = rng.uniform(0.6, 1.1), rng.uniform(0.14, 0.28), rng.uniform(0.2, 0.45)
        sweep = np.radians(rng.uniform(35, 55))
    wing_x = rng.uniform(-0.2, -0.05) if delta else rng.uniform(-0.1, 0.05)
    parts.append(wing(span, chord, taper, sweep, np.radians(rng.uniform(-5, 4)), 0.06, np.array([wing_x, 0.0, 0.0])))
    fin_height, fin_chord = rng.uniform(0.1, 0.22), rng.uniform(0.1, 0.2)
    twin = rng.random() < 0.3
    fin_sweep = np.radians(rng.uniform(35, 55))
    for y in ((-radius, radius) if twin else (0.0,)):
        parts.append(wing(fin_height, fin_chord, 0.4, fin_sweep, 0.0, 0.08,
                          np.array([-0.5 + fin_chord * 0.6, y, radius * 0.5]), vertical=True, half=True, stations=5))
    if not delta:
        parts.append(wing(span * rng.uniform(0.3, 0.45), fin_chord, 0.5, sweep, 0.0, 0.08,
                          np.array([-0.5 + fin_chord * 0.5, 0.0, 0.0]), stations=5))
    canards = delta and rng.random() < 0.3
    if canards:
        parts.append(wing(span * 0.3, chord * 0.25, 0.4, sweep, 0.0, 0.06, np.array([0.25, 0.0, radius * 0.3]),
                          stations=5))
    params = dict(radius=radius, delta=delta, span=span, chord=chord, taper=taper, sweep=float(sweep),
                  wing_x=wing_x, twin_fins=twin, canards=canards)
    return parts, params, np.array([0.5, 0.0, 0.0])


def propeller_plane(rng: np.random.Generator):
    """Light and transport propeller planes: straight wings, a nose or twin propellers, fixed gear."""
    radius = rng.uniform(0.05, 0.09)
    upsweep = rng.uniform(0.3, 0.8) * radius
    parts = [fuselage(radius, rng.uniform(0.06, 0.14), rng.uniform(0.3, 0.45), upsweep, rng.uniform(1.0, 1.3))]
    span, chord = rng.uniform(0.9, 1.4), rng.uniform(0.1, 0.18)
    high = rng.random() < 0.5
    wing_x, wing_z = rng.uniform(0.05, 0.2), (0.8 if high else -0.6) * radius
    dihedral = np.radians(rng.uniform(0, 6))
    parts.append(wing(span, chord, rng.uniform(0.6, 1.0), np.radians(rng.uniform(0, 6)), dihedral, 0.12,
                      np.array([wing_x, 0.0, wing_z])))
    fin_chord = rng.uniform(0.1, 0.18)
    parts.append(wing(rng.uniform(0.1, 0.18), fin_chord, 0.6, np.radians(rng.uniform(15, 35)), 0.0, 0.1,
                      np.array([-0.5 + fin_chord * 0.6, 0.0, upsweep + radius * 0.5]), vertical=True, half=True, stations=5))
    parts.append(wing(span * 0.35, fin_chord * 0.9, 0.7, 0.0, 0.0, 0.1,
                      np.array([-0.5 + fin_chord * 0.5, 0.0, upsweep + radius * 0.5]), stations=5))
    twin = rng.random() < 0.4
    blade = rng.uniform(0.08, 0.16)
    hubs = [(wing_x + chord * 0.7, sy * span * 0.22, wing_z) for sy in (-1, 1)] if twin else [(0.5, 0.0, 0.0)]
    for hub in hubs:
        hub = np.asarray(hub)
        if twin:
            parts.append(rod(hub - (chord * 1.2, 0, 0), hub, radius * 0.5, 12))
        parts.append(box((0.01, 0.025, 2 * blade), hub + (0.01, 0, 0)))
    gear = rng.random() < 0.5
    if gear:
        for sy in (-1, 1):
            foot = np.array([wing_x, sy * radius * 1.5, -radius - 0.06])
            parts.append(rod((wing_x, sy * radius * 0.6, -radius * 0.5), foot, 0.008, 6))
            parts.append(wheel(foot, 0.025, 0.015, 12))
    params = dict(radius=radius, upsweep=upsweep, span=span, chord=chord, high_wing=high,
                  twin=twin, blade=blade, gear=gear)
    return parts, params, np.array([0.5, 0.0, 0.0])


def _body(xs: np.ndarray, top: np.ndarray, bottom: float, width: float, roundness: float, stations: int = 24):
    """A car body lofted along x: its roof line ``top`` (heights at ``xs``) over a flat ``bottom``."""
    rings = []
    for x in np.linspace(xs[0], xs[-1], stations):
        high = np.interp(x, xs, top)
        ring = superellipse(16, width / 2, (high - bottom) / 2, roundness)
        rings.append(np.column_stack([np.full(16, x), ring[:, 0], ring[:, 1] + (high + bottom) / 2]))
    return loft(np.array(rings))


def vehicle(rng: np.random.Generator):
    """Vans, box trucks and low sports cars."""
    kind = str(rng.choice(["van", "truck", "sports"]))
    width = rng.uniform(0.36, 0.5)
    wheel_radius = rng.uniform(0.06, 0.1)
    clearance = rng.uniform(0.02, 0.05) if kind == "sports" else rng.uniform(0.05, 0.1)
    roundness = rng.uniform(3.0, 8.0)
    axles = [0.33, -0.33]
    if kind == "van":
        height, hood = rng.uniform(0.35, 0.55), rng.uniform(0.05, 0.2)
        nose = height * rng.uniform(0.45, 0.7)
        parts = [_body(np.array([-0.5, 0.5 - hood - 0.08, 0.5 - hood, 0.5]), np.array([height, height, nose, nose * 0.9]),
                       clearance, width, roundness)]
    elif kind == "truck":
        cab, height = rng.uniform(0.22, 0.32), rng.uniform(0.35, 0.5)
        cargo = height * rng.uniform(1.0, 1.3)
        parts = [_body(np.array([0.5 - cab, 0.5 - cab * 0.3, 0.5]), np.array([height, height, height * 0.6]),
                       clearance, width, roundness, stations=10),
                 box((1.0 - cab - 0.03, width * rng.uniform(1.0, 1.1), cargo - clearance),
                     ((0.5 - cab - 0.03 - 0.5) / 2, 0, (cargo + clearance) / 2))]
        if rng.random() < 0.5:
            axles = [0.33, -0.2, -0.37]
    else:
        deck, roof = rng.uniform(0.12, 0.18), rng.uniform(0.07, 0.13)
        cabin = rng.uniform(-0.25, -0.05)
        parts = [_body(np.array([-0.5, -0.4, cabin - 0.1, cabin + 0.12, cabin + 0.25, 0.5]),
                       np.array([deck, deck + 0.01, deck + roof, deck + roof, deck + 0.015, deck * 0.7]),
                       clearance, width * 1.05, roundness)]
    tyre = rng.uniform(0.05, 0.08)
    for x in axles:
        for sy in (-1, 1):
            parts.append(wheel((x, sy * (width / 2 - tyre * 0.3), wheel_radius), wheel_radius, tyre))
    params = dict(kind=kind, width=width, wheel_radius=wheel_radius, clearance=clearance,
                  roundness=roundness, axles=len(axles))
    return parts, params, np.array([0.5, 0.0, clearance + 0.1])


def faceted(generate):
    """The family of ``generate``'s shapes with the body revolved in 6 to 16 flat sections, as low-poly
    models of revolved objects are."""
    def family(rng: np.random.Generator):
        sections = int(rng.integers(6, 17))
        parts, params, front = generate(rng, sections=sections)
        return parts, {**params, "sections": sections}, front

    family.__name__ = f"faceted_{generate.__name__}"
    return family


def deep_bowl(rng: np.random.Generator):
    """Deep bowls with straight or slightly curved walls: soup, cereal and mixing bowls."""
    height = rng.uniform(0.55, 1.0)
    base = rng.uniform(0.55, 0.85)
    wall = rng.uniform(0.03, 0.08)
    bend = rng.uniform(0.6, 1.3)
    foot = rng.uniform(0.02, 0.06) if rng.random() < 0.4 else 0.0
    t = np.linspace(0, 1, 16)
    outer = [(0.0, 0.0)] + ([(base * 0.9, 0.0), (base * 0.9, foot)] if foot else [])
    outer += list(zip(base + (1 - base) * t ** bend, foot + (height - foot) * t))
    parts = [lathe(shell_profile(np.array(outer), wall), sections=48)]
    params = dict(height=height, base=base, wall=wall, bend=bend, foot=foot)
    return parts, params, np.array([1.0, 0.0, height])


def squeeze_tube(rng: np.random.Generator):
    """Squeeze tubes: an oval section at the cap end that flattens to a crimped seal at the other."""
    length = rng.uniform(2.5, 5.0)
    seal = rng.uniform(0.08, 0.25)
    top_width = rng.uniform(0.55, 0.85)
    thickness = rng.uniform(0.4, 0.75)
    rise = rng.uniform(0.3, 0.7)
    shoulder = rng.uniform(0.1, 0.4)
    cap = rng.uniform(0.3, 0.6)
    t, u = np.linspace(0, 1, 18)[1:], np.linspace(0, 1, 6)[1:]
    z = np.concatenate([[0.0, seal], seal + (length - seal) * t, length + shoulder * u])
    a = np.concatenate([[1.0, 1.0], 1 + (top_width - 1) * t, top_width + (cap - top_width) * u])
    b = np.concatenate([[0.03, 0.03], 0.03 + (thickness - 0.03) * t ** rise,
                        thickness + (min(cap, thickness) - thickness) * u])
    parts = [loft(_rings_z(z, a, b, rng.uniform(2.0, 2.6)))]
    cap_height = rng.uniform(0.3, 0.9)
    flip = rng.random() < 0.5
    top = z[-1]
    if flip:
        parts.append(loft(_rings_z(np.array([top, top + cap_height]), np.full(2, cap * 1.2),
                                   np.full(2, min(cap * 1.2, thickness)), 3.0)))
    else:
        parts.append(rod((0, 0, top), (0, 0, top + cap_height), min(cap, thickness), 24))
    params = dict(length=length, seal=seal, top_width=top_width, thickness=thickness, rise=rise,
                  shoulder=shoulder, cap=cap, cap_height=cap_height, flip=flip)
    return parts, params, np.array([1.0, 0.0, seal])


def longship(rng: np.random.Generator):
    """Open boats with raised stem and stern posts, one mast with a broad square sail, oars or shields."""
    shape, beam, depth, freeboard = _drawn_hull(
        rng, (0.22, 0.42), (0.07, 0.15), (0.3, 0.8), (0.05, 0.3), (0.5, 1.2), (1.2, 2.5), (0.02, 0.1))
    parts = [shape]
    rise = rng.uniform(0.08, 0.3)
    for end in (-1, 1):
        angle = np.linspace(0, np.pi * rng.uniform(0.4, 0.9), 9)
        path = np.stack([end * (0.47 + rise * 0.4 * np.sin(angle)), np.zeros(9),
                         freeboard + rise * (1 - np.cos(angle))], 1)
        parts.append(tube(path, rng.uniform(0.012, 0.03), sections=8))
    mast = rng.uniform(0.35, 0.8)
    x = rng.uniform(-0.08, 0.1)
    parts.append(rod((x, 0, freeboard), (x, 0, freeboard + mast), 0.012, 8))
    width, drop = rng.uniform(0.3, 0.75), mast * rng.uniform(0.45, 0.75)
    parts.append(rod((x, -width / 2, freeboard + mast * 0.97), (x, width / 2, freeboard + mast * 0.97), 0.008, 6))
    parts.append(box((0.006, width, drop), (x, 0, freeboard + mast * 0.97 - drop / 2)))
    extras = str(rng.choice(["oars", "shields", "none"]))
    count = int(rng.integers(4, 11))
    for xi in np.linspace(-0.3, 0.3, count):
        for side in (-1, 1):
            if extras == "oars":
                parts.append(rod((xi, side * beam * 0.45, freeboard), (xi, side * beam * 1.4, -depth * 0.6), 0.006, 6))
            elif extras == "shields":
                parts.append(wheel((xi, side * beam * 0.5, freeboard), 0.6 / count / 2, 0.01, 12))
    params = dict(beam=beam, depth=depth, freeboard=freeboard, rise=rise, mast=mast, sail_width=width,
                  sail_drop=drop, extras=extras, count=count)
    return parts, params, np.array([0.5, 0.0, freeboard])


def liner(rng: np.random.Generator):
    """Cruise ships and ferries: a tall hull under decks stacked along most of its length, with funnels."""
    shape, beam, depth, freeboard = _drawn_hull(
        rng, (0.13, 0.22), (0.05, 0.1), (1.0, 2.2), (0.6, 0.95), (0.5, 1.0), (1.5, 3.5), (0.0, 0.04))
    parts = [shape]
    decks = int(rng.integers(2, 7))
    length = rng.uniform(0.45, 0.8)
    centre = rng.uniform(-0.15, 0.05)
    level = freeboard
    for k in range(decks):
        height = rng.uniform(0.02, 0.045)
        size = length * (1 - 0.08 * k)
        parts.append(box((size, beam * (0.9 - 0.04 * k), height), (centre - 0.03 * k, 0, level + height / 2)))
        level += height
    funnels = int(rng.integers(0, 4))
    for k in range(funnels):
        fx = centre - 0.1 * k + 0.05
        parts.append(rod((fx, 0, level), (fx - 0.02, 0, level + rng.uniform(0.04, 0.1)), beam * 0.15, 12))
    params = dict(beam=beam, depth=depth, freeboard=freeboard, decks=decks, length=length, centre=centre,
                  funnels=funnels)
    return parts, params, np.array([0.5, 0.0, freeboard])


def tall_can(rng: np.random.Generator, *, sections: int = 48):
    """Beverage cans, standard to slim: the base can 3 to 5.5 radii tall (a 330 ml can is about 3.5,
    a 500 ml or a slim one about 5)."""
    return can(rng, height=(3.0, 5.5), sections=sections)


def sloped_bottle(rng: np.random.Generator, *, sections: int = 48):
    """Bottles whose shoulder slopes over 1.3 to 2.8 radii into a neck of 0.2 to 0.6: wine, juice and
    cleaner bottles with a long taper."""
    return bottle(rng, shoulder=(1.3, 2.8), neck=(0.2, 0.6), sections=sections)


def tall_mug(rng: np.random.Generator):
    """Tall mugs, 1.9 to 2.8 rim radii high: coffee, latte and travel mugs."""
    return mug(rng, height=(1.9, 2.8))


FAMILIES = {
    "bowl": (wide_bowl,),
    "bottle": (flat_bottle,),
    "can": (tin,),
    "mug": (square_mug,),
    "plane": (jet, propeller_plane),
    "car": (vehicle,),
    "chair": (armchair, office_chair),
    "watercraft": (sailing_ship, cabin_cruiser),
}

FAMILIES2 = {
    "bowl": (deep_bowl, faceted(bowl)),
    "bottle": (squeeze_tube, faceted(bottle)),
    "can": (faceted(can),),
    "mug": (faceted(mug),),
    "basket": (faceted(basket),),
    "watercraft": (longship, liner),
}

FAMILIES3 = {
    "bottle": (sloped_bottle, faceted(sloped_bottle)),
    "can": (tall_can, faceted(tall_can)),
    "mug": (tall_mug,),
}

RECIPES = {"wide": FAMILIES, "wide2": FAMILIES2, "wide3": FAMILIES3}
"""The extra families of each recipe of ``make_shape(..., families=...)`` beyond ``base``."""
