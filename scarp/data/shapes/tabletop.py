"""Generators of the revolved tabletop categories: bowl, bottle, can, mug, basket.

Each ``generate(rng)`` returns ``(parts, params, front)``: trimesh parts in
a frame with +z up and +x front, the parameters drawn, and a (3,) landmark
on the front (the handle's outermost point for mugs; the rim at +x otherwise).
``sections`` is the number of segments a body is revolved in (48: round to
the eye; 6-16: the faceted bodies of low-poly models).
"""

from __future__ import annotations

import numpy as np

from scarp.data.shapes.build import box, lathe, shell_profile, superellipse, tube


def bowl(rng: np.random.Generator, *, sections: int = 48):
    height = rng.uniform(0.3, 0.7)
    base = rng.uniform(0.2, 0.6)
    bulge = rng.uniform(0.3, 1.0)
    wall = rng.uniform(0.015, 0.06)
    foot = rng.uniform(0.02, 0.08) if rng.random() < 0.6 else 0.0
    flare = rng.uniform(0.0, 0.08) if rng.random() < 0.4 else 0.0
    z = np.linspace(0, 1, 20) ** 1.3
    outer = [(0.0, 0.0)]
    if foot:
        outer += [(base * 0.85, 0.0), (base * 0.85, foot)]
    outer += [(base + (1 - base) * t ** bulge, foot + (height - foot) * t) for t in z]
    if flare:
        outer.append((1 + flare, height + flare * 0.3))
    parts = [lathe(shell_profile(np.array(outer), wall), sections=sections)]
    params = dict(height=height, base=base, bulge=bulge, wall=wall, foot=foot, flare=flare)
    return parts, params, np.array([1 + flare, 0.0, height])


def bottle(rng: np.random.Generator, *, shoulder: tuple[float, float] = (0.3, 1.3),
           neck: tuple[float, float] = (0.18, 0.5), sections: int = 48):
    """A bottle; ``shoulder`` and ``neck`` are the ranges of the shoulder's length and the neck's radius."""
    body = rng.uniform(1.2, 3.5)
    top_ratio = rng.uniform(0.75, 1.1)
    waist = rng.uniform(0.0, 0.12) if rng.random() < 0.35 else 0.0
    shoulder = rng.uniform(*shoulder)
    shoulder_shape = rng.uniform(0.5, 2.5)
    neck = rng.uniform(*neck)
    neck_height = rng.uniform(0.2, 1.4)
    cap = rng.random() < 0.6
    cap_radius = neck * rng.uniform(1.05, 1.35)
    cap_height = rng.uniform(0.15, 0.6)
    fillet = rng.uniform(0.02, 0.15)
    t = np.linspace(0, 1, 16)
    radius_body = 1 + (top_ratio - 1) * t - waist * np.sin(np.pi * t)
    profile = [(0.0, 0.0), (1 - fillet, 0.0)]
    profile += list(zip(radius_body, fillet + (body - fillet) * t))
    s = np.linspace(0, 1, 12)[1:]
    r_shoulder = neck + (top_ratio - neck) * (1 - s ** shoulder_shape) ** 0.7
    profile += list(zip(r_shoulder, body + shoulder * s))
    top = body + shoulder + neck_height
    profile += [(neck, top - 0.05), (neck * 1.08, top - 0.03), (neck * 1.08, top)]
    if cap:
        profile += [(cap_radius, top), (cap_radius, top + cap_height), (0.0, top + cap_height)]
    else:
        profile += [(0.0, top)]
    params = dict(body=body, top_ratio=top_ratio, waist=waist, shoulder=shoulder, shoulder_shape=shoulder_shape,
                  neck=neck, neck_height=neck_height, cap=cap, cap_radius=cap_radius, cap_height=cap_height)
    return [lathe(np.array(profile), sections=sections)], params, np.array([1.0, 0.0, body / 2])


def can(rng: np.random.Generator, *, height: tuple[float, float] = (0.9, 3.0), sections: int = 48):
    """A can; ``height`` is the range of its height, in radii."""
    height = rng.uniform(*height)
    soda = rng.random() < 0.5
    neck = rng.uniform(0.75, 0.9) if soda else 0.97
    neck_height = rng.uniform(0.08, 0.25) * height if soda else 0.03
    ribs = int(rng.integers(0, 6)) if not soda else 0
    rim = rng.uniform(0.01, 0.04)
    inset = rng.uniform(0.02, 0.08)
    z = np.linspace(0.04, height - neck_height, 30)
    radius = 1 + (0.012 * np.sin(np.pi * ribs * (z - z[0]) / (z[-1] - z[0])) ** 2 if ribs else 0)
    profile = [(0.0, inset), (0.9, 0.0), (1.0, 0.04)] + list(zip(np.broadcast_to(radius, z.shape), z))
    profile += [(neck + (1 - neck) * 0.3, height - neck_height * 0.3), (neck + rim, height),
                (neck, height + rim), (neck - rim, height), (0.0, height - inset)]
    params = dict(height=height, soda=soda, neck=neck, neck_height=neck_height, ribs=ribs, rim=rim, inset=inset)
    return [lathe(np.array(profile), sections=sections)], params, np.array([1.0, 0.0, height / 2])


def mug(rng: np.random.Generator, *, thickness: tuple[float, float] = (0.04, 0.1),
        squareness: tuple[float, float] = (2.0, 5.0), height: tuple[float, float] = (0.8, 1.9),
        sections: int = 48):
    """A mug; ``thickness``, ``squareness`` and ``height`` are the ranges of the handle's tube radius,
    of its loop's superellipse exponent and of the mug's height in rim radii."""
    height = rng.uniform(*height)
    base = rng.uniform(0.7, 1.0)
    belly = rng.uniform(-0.08, 0.12)
    wall = rng.uniform(0.04, 0.1)
    t = np.linspace(0, 1, 16)
    radius = base + (1 - base) * t + belly * np.sin(np.pi * t)
    outer = np.array([(0.0, 0.0)] + list(zip(radius, height * t)))
    body = lathe(shell_profile(outer, wall), sections=sections)
    low, high = rng.uniform(0.12, 0.35) * height, rng.uniform(0.65, 0.9) * height
    reach = rng.uniform(0.3, 0.75)
    squareness = rng.uniform(*squareness)
    thickness = rng.uniform(*thickness)
    r_low = np.interp(low, height * t, radius) - thickness
    r_high = np.interp(high, height * t, radius) - thickness
    curve = superellipse(40, reach, (high - low) / 2, squareness)
    curve = curve[(curve[:, 0] >= 0)]
    curve = curve[np.argsort(np.arctan2(curve[:, 1], curve[:, 0]))]
    root = np.interp(curve[:, 1], [-(high - low) / 2, (high - low) / 2], [r_low, r_high])
    path = np.stack([root + curve[:, 0], np.zeros(len(curve)), (low + high) / 2 + curve[:, 1]], axis=1)
    handle = tube(path, thickness, sections=10)
    params = dict(height=height, base=base, belly=belly, wall=wall, handle_low=low, handle_high=high,
                  reach=reach, squareness=squareness, thickness=thickness)
    front = path[np.argmax(path[:, 0])]
    return [body, handle], params, front


def basket(rng: np.random.Generator, *, sections: int = 48):
    height = rng.uniform(0.35, 0.9)
    wall = rng.uniform(0.02, 0.05)
    rectangular = rng.random() < 0.5
    width = rng.uniform(0.55, 1.0)
    flare = rng.uniform(0.0, 0.25)
    if rectangular:
        parts = [box((2, 2 * width, wall), (0, 0, wall / 2))]
        for sign in (-1, 1):
            parts.append(box((wall, 2 * width, height), (sign * (1 - wall / 2), 0, height / 2)))
            parts.append(box((2, wall, height), (0, sign * (width - wall / 2), height / 2)))
        half_y = width
    else:
        t = np.linspace(0, 1, 12)
        outer = np.array([(0.0, 0.0)] + list(zip(1 - flare + flare * t, height * t)))
        parts = [lathe(shell_profile(outer, wall), sections=sections)]
        half_y = 1.0
    handle = rng.random() < 0.8
    arch = rng.uniform(0.4, 1.2)
    thickness = rng.uniform(0.025, 0.06)
    if handle:
        angle = np.linspace(0, np.pi, 17)
        path = np.stack([np.zeros_like(angle), -half_y * np.cos(angle) * 0.97, height + arch * np.sin(angle)], 1)
        parts.append(tube(path, thickness, sections=8))
    params = dict(height=height, wall=wall, rectangular=rectangular, width=width, flare=flare, handle=handle,
                  arch=arch, thickness=thickness)
    return parts, params, np.array([1.0, 0.0, height])
