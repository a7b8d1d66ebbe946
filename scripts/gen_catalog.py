#!/usr/bin/env python3
"""Generates assets/objects.json and assets/environments.json (parametric hulls written as points)."""
import json, math, sys

OUT = sys.argv[1]
R4 = lambda v: round(v + 0.0, 4)

objs = []

def add(id, name, cat, geom, size, tasks, color, friction=0.8, restitution=0.05, mass=None, density=None):
    o = {"id": id, "name": name, "category": cat, "geometry": geom, "size_m": R4(size)}
    if mass is not None:
        o["mass_kg"] = mass
    else:
        o["density_kg_m3"] = density
    o.update({"friction": friction, "restitution": restitution, "color": color, "tasks": tasks})
    objs.append(o)

SMALL = ["grasp", "handover"]

def rgba(r, g, b, a=1.0):
    return [round(r, 3), round(g, 3), round(b, 3), a]

def sphere(r):
    return {"type": "sphere", "radius": r}, 2 * r

def cuboid(x, y, z):
    return {"type": "cuboid", "half_extents": [R4(x / 2), R4(y / 2), R4(z / 2)]}, max(x, y, z)

def cyl(d, h):
    return {"type": "cylinder", "radius": R4(d / 2), "half_height": R4(h / 2)}, max(d, h)

def hull(points):
    xs = [p[0] for p in points]; ys = [p[1] for p in points]; zs = [p[2] for p in points]
    c = [(max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2, (max(zs) + min(zs)) / 2]
    pts = [[R4(p[0] - c[0]), R4(p[1] - c[1]), R4(p[2] - c[2])] for p in points]
    # dedupe after rounding
    seen, out = set(), []
    for p in pts:
        t = tuple(p)
        if t not in seen:
            seen.add(t); out.append(p)
    size = max(max(xs) - min(xs), max(ys) - min(ys), max(zs) - min(zs))
    return {"type": "convex_hull", "points": out}, size

def ring(n, rx, ry, z, cx=0.0, cy=0.0, phase=None):
    # a polygon with a flat edge facing -y... used for upright bodies (z = height)
    ph = math.pi / n if phase is None else phase
    return [[cx + rx * math.cos(ph + 2 * math.pi * k / n), cy + ry * math.sin(ph + 2 * math.pi * k / n), z] for k in range(n)]

def lying(sections, n=10, curve=None, support=None):
    """Elongated body along x from sections (x, ry, rz) of an n-gon with a flat bottom edge.
    It rests on ONE quad face spanned by the bottom edges of two support sections (rapier builds
    contacts from at most 4 vertices of a face); every other section is lifted clear of that
    plane by at least 2 mm and 4 degrees so the hull does not merge it into the resting face."""
    secs = []
    for (x, ry, rz) in sections:
        cy = curve(x) if curve else 0.0
        pts = []
        for k in range(n):
            a = -math.pi / 2 + math.pi / n + 2 * math.pi * k / n
            pts.append([x, cy + ry * math.cos(a), rz * math.sin(a)])
        secs.append(pts)
    xs = [x for (x, _, _) in sections]
    area = [ry * rz for (_, ry, rz) in sections]
    # centre of mass along x and y from frustums between sections
    wsum = wx = wy = 0.0
    for k in range(len(sections) - 1):
        a0, a1 = area[k], area[k + 1]
        v = (a0 + a1 + math.sqrt(a0 * a1)) / 3 * (xs[k + 1] - xs[k])
        cyk = [(curve(x) if curve else 0.0) for x in (xs[k], xs[k + 1])]
        wsum += v; wx += v * (xs[k] + xs[k + 1]) / 2; wy += v * (cyk[0] + cyk[1]) / 2
    comx = wx / wsum
    if support is None:
        left = [k for k in range(len(xs)) if xs[k] < comx - 0.015]
        right = [k for k in range(len(xs)) if xs[k] > comx + 0.015]
        i = max(left, key=lambda k: (sections[k][2], -abs(xs[k] - comx)))
        j = max(right, key=lambda k: (sections[k][2], -abs(xs[k] - comx)))
    else:
        i, j = support
    zb = [-rz * math.cos(math.pi / n) for (_, _, rz) in sections]
    th = math.atan2(zb[j] - zb[i], xs[j] - xs[i])
    c, s_ = math.cos(th), math.sin(th)
    out = []
    for k, pts in enumerate(secs):
        rot = [[p[0] * c + p[2] * s_, p[1], -p[0] * s_ + p[2] * c] for p in pts]
        out.append(rot)
    z0 = min(p[2] for p in out[i])
    for pts in out:
        for p in pts:
            p[2] -= z0
    xi, xj = out[i][0][0], out[j][0][0]
    for k, pts in enumerate(out):
        if k in (i, j):
            continue
        xk = pts[0][0]
        d = min(abs(xk - xi), abs(xk - xj))
        zmin = max(0.002, math.tan(math.radians(4)) * d)
        for p in pts:
            p[2] = max(p[2], zmin)
    return hull([p for pts in out for p in pts])

def bottle(rb, hb, hs, rn, hn, n=16, sx=1.0, sy=1.0, body_n=None):
    bn = body_n or n
    rbx, rby = rb * sx, rb * sy
    if bn == 4:
        pts = ring(4, rbx, rby, 0.0, phase=math.pi / 4)
    else:
        # A square foot chamfered into the round body: the face it stands on has 4 vertices.
        pts = ring(4, 0.95 * rbx, 0.95 * rby, 0.0, phase=math.pi / 4) + ring(bn, rbx, rby, 0.004)
    pts += ring(bn, rbx, rby, hb, phase=math.pi / 4 if bn == 4 else None)
    pts += ring(n, rn, rn, hb + hs) + ring(n, rn, rn, hb + hs + hn)
    return hull(pts)

def container(kind, r, h, wall, segments=None):
    g = {"type": kind, "radius": r, "height": h, "wall": wall}
    if segments:
        g["segments"] = segments
    return g, max(2 * r, h)

def prism_upright(n, rc, h):
    return hull(ring(n, rc, rc, 0.0) + ring(n, rc, rc, h))

# ---------------------------------------------------------------- ball
balls = [
    ("tennis_ball", "Tennis ball", 0.0335, 0.058, rgba(0.80, 0.90, 0.20), 0.9, SMALL),
    ("bowling_ball", "Bowling ball", 0.109, 6.35, rgba(0.15, 0.15, 0.45), 0.5, ["grasp"]),
    ("baseball", "Baseball", 0.0366, 0.145, rgba(0.95, 0.93, 0.88), 0.8, SMALL),
    ("golf_ball", "Golf ball", 0.0214, 0.046, rgba(0.98, 0.98, 0.98), 0.6, SMALL),
    ("softball", "Softball", 0.0485, 0.19, rgba(0.95, 0.95, 0.30), 0.8, SMALL),
    ("orange", "Orange", 0.038, 0.16, rgba(1.00, 0.55, 0.05), 0.8, SMALL),
    ("apple", "Apple", 0.040, 0.18, rgba(0.80, 0.10, 0.10), 0.7, SMALL),
    ("pool_ball", "Pool ball", 0.0286, 0.17, rgba(0.90, 0.80, 0.10), 0.4, SMALL),
    ("rubber_ball", "Rubber ball", 0.030, 0.06, rgba(0.20, 0.50, 0.90), 1.0, SMALL),
    ("foam_ball", "Foam ball", 0.045, 0.02, rgba(0.95, 0.40, 0.60), 1.0, SMALL),
    ("lacrosse_ball", "Lacrosse ball", 0.0318, 0.145, rgba(0.97, 0.97, 0.97), 1.0, SMALL),
    ("cricket_ball", "Cricket ball", 0.036, 0.16, rgba(0.60, 0.05, 0.05), 0.7, SMALL),
    ("basketball", "Basketball", 0.120, 0.62, rgba(0.90, 0.45, 0.10), 0.9, ["lift"]),
    ("soccer_ball", "Soccer ball", 0.110, 0.43, rgba(0.95, 0.95, 0.95), 0.8, ["lift"]),
    ("volleyball", "Volleyball", 0.105, 0.27, rgba(0.95, 0.90, 0.60), 0.8, ["lift"]),
]
for id, name, r, m, col, fr, tasks in balls:
    g, s = sphere(r)
    add(id, name, "ball", g, s, tasks, col, friction=fr, restitution=0.1, mass=m)

# ---------------------------------------------------------------- box
add("cube", "Cube (5 cm, wood)", "box", *cuboid(0.05, 0.05, 0.05), SMALL, rgba(0.85, 0.20, 0.20), density=600)
small_boxes = [
    ("cube_4cm", "Cube (4 cm, wood)", (0.04, 0.04, 0.04), None, 600, rgba(0.20, 0.70, 0.30)),
    ("cube_6cm", "Cube (6 cm, wood)", (0.06, 0.06, 0.06), None, 600, rgba(0.20, 0.40, 0.85)),
    ("cube_7cm", "Cube (7 cm, foam)", (0.07, 0.07, 0.07), None, 150, rgba(0.95, 0.85, 0.20)),
    ("cube_8cm", "Cube (8 cm, plastic)", (0.08, 0.08, 0.08), None, 300, rgba(0.60, 0.30, 0.80)),
    ("rubik_cube", "Puzzle cube", (0.057, 0.057, 0.057), 0.10, None, rgba(0.95, 0.95, 0.95)),
    ("soap_bar", "Soap bar", (0.09, 0.055, 0.03), 0.12, None, rgba(0.95, 0.90, 0.80)),
    ("juice_box", "Juice box", (0.063, 0.04, 0.105), 0.21, None, rgba(0.95, 0.60, 0.10)),
    ("sponge", "Kitchen sponge", (0.10, 0.07, 0.03), 0.015, None, rgba(0.95, 0.85, 0.25)),
    ("tea_box", "Tea box", (0.12, 0.065, 0.07), 0.10, None, rgba(0.20, 0.55, 0.35)),
    ("wooden_block", "Wooden block", (0.08, 0.04, 0.04), None, 650, rgba(0.75, 0.55, 0.35)),
    ("milk_carton", "Milk carton (1 l)", (0.07, 0.07, 0.195), 1.05, None, rgba(0.95, 0.95, 1.00)),
    ("toothpaste_box", "Toothpaste box", (0.19, 0.04, 0.04), 0.12, None, rgba(0.90, 0.20, 0.30)),
]
for id, name, dims, m, d, col in small_boxes:
    add(id, name, "box", *cuboid(*dims), SMALL, col, mass=m, density=d)

# Lift boxes: x = depth away from the robot, y = between the two palms, z = height.
lift_boxes = [
    ("box", "Box (30x20x15 cm, 1 kg)", (0.30, 0.20, 0.15), 1.0, rgba(0.76, 0.60, 0.42), 0.8),
    ("box_0p1kg", "Very light box (0.1 kg)", (0.30, 0.20, 0.15), 0.1, rgba(0.90, 0.85, 0.70), 0.8),
    ("box_10kg", "Heavy box (10 kg)", (0.30, 0.20, 0.15), 10.0, rgba(0.55, 0.40, 0.25), 0.8),
    ("box_50kg", "Very heavy box (50 kg)", (0.30, 0.20, 0.15), 50.0, rgba(0.35, 0.25, 0.15), 0.8),
    ("shoe_box", "Shoe box", (0.33, 0.20, 0.12), 0.7, rgba(0.85, 0.30, 0.20), 0.7),
    ("cardboard_box_small", "Small cardboard box", (0.25, 0.25, 0.20), 0.5, rgba(0.80, 0.65, 0.45), 0.8),
    ("cardboard_box_large", "Large cardboard box", (0.40, 0.30, 0.25), 2.0, rgba(0.70, 0.55, 0.38), 0.8),
    ("storage_bin", "Storage bin (closed)", (0.36, 0.26, 0.18), 1.5, rgba(0.30, 0.50, 0.80), 0.6),
    ("tool_case", "Tool case", (0.40, 0.22, 0.12), 3.5, rgba(0.15, 0.15, 0.15), 0.7),
    ("cooler_box", "Cooler box", (0.35, 0.25, 0.28), 3.0, rgba(0.20, 0.45, 0.80), 0.6),
    ("book_stack", "Stack of books", (0.28, 0.21, 0.10), 3.0, rgba(0.50, 0.20, 0.20), 0.7),
    ("wine_crate", "Wooden crate", (0.34, 0.26, 0.18), 2.5, rgba(0.70, 0.50, 0.30), 0.9),
    ("foam_block", "Foam block", (0.40, 0.20, 0.20), 0.3, rgba(0.90, 0.90, 0.50), 1.0),
]
for id, name, dims, m, col, fr in lift_boxes:
    add(id, name, "box", *cuboid(*dims), ["lift"], col, friction=fr, mass=m)

# ---------------------------------------------------------------- can (cylinders, axis z, upright)
cans = [
    ("coke_can", "Cola can (330 ml)", 0.066, 0.122, 0.37, rgba(0.85, 0.05, 0.10), 0.6, SMALL),
    ("soup_can", "Soup can", 0.066, 0.101, 0.35, rgba(0.80, 0.15, 0.15), 0.6, SMALL),
    ("tuna_can", "Tuna can", 0.085, 0.040, 0.17, rgba(0.30, 0.50, 0.85), 0.6, SMALL),
    ("slim_can", "Slim can (250 ml)", 0.053, 0.134, 0.27, rgba(0.20, 0.30, 0.90), 0.6, SMALL),
    ("beer_can", "Tall can (500 ml)", 0.066, 0.157, 0.52, rgba(0.85, 0.75, 0.20), 0.6, SMALL),
    ("chips_tube", "Chips tube", 0.075, 0.250, 0.20, rgba(0.85, 0.10, 0.10), 0.7, SMALL),
    ("coffee_can", "Coffee can", 0.100, 0.140, 0.50, rgba(0.30, 0.20, 0.15), 0.6, SMALL),
    ("spray_can", "Spray can", 0.065, 0.200, 0.35, rgba(0.70, 0.70, 0.75), 0.5, SMALL),
    ("candle", "Pillar candle", 0.070, 0.100, 0.35, rgba(0.97, 0.95, 0.85), 0.7, SMALL),
    ("glue_stick", "Glue stick", 0.030, 0.100, 0.04, rgba(0.95, 0.95, 0.30), 0.8, SMALL),
    ("battery_d", "D battery", 0.034, 0.061, 0.14, rgba(0.20, 0.20, 0.20), 0.6, SMALL),
    ("paint_tin", "Paint tin", 0.090, 0.100, 0.60, rgba(0.75, 0.75, 0.78), 0.6, SMALL),
    ("paint_bucket", "Paint bucket (5 l)", 0.240, 0.200, 4.5, rgba(0.95, 0.95, 0.95), 0.7, ["lift"]),
    ("waste_bin", "Waste bin", 0.260, 0.300, 1.0, rgba(0.40, 0.40, 0.45), 0.7, ["lift"]),
    ("flower_pot", "Flower pot", 0.220, 0.200, 2.5, rgba(0.75, 0.40, 0.25), 0.9, ["lift"]),
]
for id, name, d, h, m, col, fr, tasks in cans:
    add(id, name, "can", *cyl(d, h), tasks, col, friction=fr, mass=m)
add("wood_cylinder", "Wooden cylinder", "can", *cyl(0.05, 0.05), SMALL, rgba(0.80, 0.60, 0.40), density=600)

# ---------------------------------------------------------------- bottle (hulls with a neck)
bottles = [
    ("water_bottle", "Water bottle (500 ml)", dict(rb=0.0325, hb=0.15, hs=0.035, rn=0.014, hn=0.025), 0.52, rgba(0.60, 0.80, 0.95, 0.6)),
    ("wine_bottle", "Wine bottle", dict(rb=0.038, hb=0.19, hs=0.04, rn=0.015, hn=0.08), 1.25, rgba(0.10, 0.30, 0.10)),
    ("beer_bottle", "Beer bottle", dict(rb=0.031, hb=0.13, hs=0.05, rn=0.013, hn=0.05), 0.55, rgba(0.45, 0.25, 0.05)),
    ("soda_bottle", "Soda bottle (1 l)", dict(rb=0.040, hb=0.18, hs=0.05, rn=0.014, hn=0.03), 1.05, rgba(0.20, 0.70, 0.30, 0.7)),
    ("ketchup_bottle", "Ketchup bottle", dict(rb=0.030, hb=0.14, hs=0.03, rn=0.015, hn=0.02), 0.45, rgba(0.80, 0.05, 0.05)),
    ("shampoo_bottle", "Shampoo bottle", dict(rb=0.035, hb=0.16, hs=0.02, rn=0.012, hn=0.02, sy=0.62), 0.35, rgba(0.30, 0.60, 0.90)),
    ("olive_oil_bottle", "Olive oil bottle", dict(rb=0.0396, hb=0.20, hs=0.03, rn=0.013, hn=0.04, body_n=4), 0.90, rgba(0.50, 0.55, 0.10, 0.8)),
    ("milk_jug", "Milk jug", dict(rb=0.050, hb=0.18, hs=0.05, rn=0.020, hn=0.03), 1.10, rgba(0.97, 0.97, 0.97)),
    ("pill_bottle", "Pill bottle", dict(rb=0.020, hb=0.06, hs=0.005, rn=0.017, hn=0.015), 0.06, rgba(0.95, 0.55, 0.10, 0.8)),
    ("sports_bottle", "Sports bottle", dict(rb=0.036, hb=0.17, hs=0.02, rn=0.020, hn=0.04), 0.70, rgba(0.10, 0.40, 0.80)),
    ("hot_sauce_bottle", "Hot sauce bottle", dict(rb=0.025, hb=0.12, hs=0.03, rn=0.010, hn=0.02), 0.25, rgba(0.90, 0.30, 0.05)),
]
for id, name, p, m, col in bottles:
    add(id, name, "bottle", *bottle(**p), SMALL, col, friction=0.6, mass=m)

# ---------------------------------------------------------------- produce (elongated, lying along x)
def profile(length, radii, ry_scale=1.0, rz_scale=1.0):
    n = len(radii)
    return [(-length / 2 + length * i / (n - 1), r * ry_scale, r * rz_scale) for i, r in enumerate(radii)]

produce = [
    ("eggplant", "Eggplant", profile(0.20, [0.012, 0.022, 0.028, 0.032, 0.035, 0.036, 0.034, 0.026, 0.012]), None, 0.30, rgba(0.30, 0.10, 0.35)),
    ("banana", "Banana", profile(0.19, [0.006, 0.014, 0.017, 0.018, 0.018, 0.017, 0.014, 0.008]), lambda x: 0.02 * (1 - (x / 0.095) ** 2), 0.12, rgba(0.95, 0.85, 0.20)),
    ("cucumber", "Cucumber", profile(0.21, [0.014, 0.020, 0.022, 0.023, 0.023, 0.022, 0.020, 0.014]), None, 0.30, rgba(0.15, 0.45, 0.15)),
    ("carrot", "Carrot", profile(0.18, [0.017, 0.016, 0.014, 0.012, 0.010, 0.008, 0.006, 0.003]), None, 0.08, rgba(0.95, 0.50, 0.05)),
    ("zucchini", "Zucchini", profile(0.22, [0.016, 0.022, 0.024, 0.025, 0.025, 0.024, 0.022, 0.015]), None, 0.32, rgba(0.20, 0.40, 0.10)),
    ("corn_cob", "Corn cob", profile(0.20, [0.020, 0.025, 0.026, 0.025, 0.024, 0.022, 0.019, 0.012]), None, 0.25, rgba(0.95, 0.80, 0.30)),
    ("sweet_potato", "Sweet potato", profile(0.16, [0.010, 0.022, 0.029, 0.031, 0.030, 0.025, 0.016, 0.008], 1.0, 0.85), None, 0.35, rgba(0.65, 0.30, 0.25)),
    ("lemon", "Lemon", profile(0.075, [0.008, 0.022, 0.028, 0.028, 0.022, 0.008]), None, 0.10, rgba(0.98, 0.90, 0.20)),
    ("mango", "Mango", profile(0.11, [0.012, 0.028, 0.035, 0.036, 0.032, 0.022, 0.010], 1.0, 0.9), None, 0.30, rgba(0.95, 0.65, 0.20)),
    ("avocado", "Avocado", profile(0.10, [0.014, 0.022, 0.027, 0.032, 0.034, 0.032, 0.020]), None, 0.20, rgba(0.20, 0.30, 0.10)),
    ("potato", "Potato", profile(0.09, [0.012, 0.026, 0.030, 0.030, 0.026, 0.012], 1.0, 0.8), None, 0.20, rgba(0.75, 0.60, 0.40)),
    ("pear", "Pear", profile(0.10, [0.010, 0.020, 0.022, 0.028, 0.034, 0.035, 0.022]), None, 0.18, rgba(0.70, 0.80, 0.20)),
    ("daikon", "Daikon radish", profile(0.30, [0.020, 0.028, 0.030, 0.030, 0.029, 0.027, 0.022, 0.012]), None, 0.70, rgba(0.97, 0.97, 0.92)),
    ("kiwi", "Kiwi", profile(0.065, [0.010, 0.022, 0.025, 0.025, 0.022, 0.010], 1.0, 0.95), None, 0.08, rgba(0.45, 0.35, 0.15)),
]
# Where the default (the fattest section on each side of the centre of mass) is not stable.
SUPPORT = {"banana": (2, 5)}
# Bananas are nearly hexagonal in section; six sides also give a wider face to lie on.
SIDES = {"banana": 6}
for id, name, secs, curve, m, col in produce:
    add(id, name, "produce", *lying(secs, n=SIDES.get(id, 10), curve=curve, support=SUPPORT.get(id)), SMALL, col, friction=0.7, mass=m)

# ---------------------------------------------------------------- cup (pour sources)
cups = [
    ("cup", "Cup", 0.040, 0.100, 0.004, 0.25, rgba(0.90, 0.90, 0.95)),
    ("mug", "Mug", 0.042, 0.095, 0.005, 0.32, rgba(0.20, 0.40, 0.70)),
    ("mug_tall", "Tall mug", 0.040, 0.120, 0.005, 0.35, rgba(0.80, 0.30, 0.20)),
    ("paper_cup", "Paper cup", 0.038, 0.095, 0.002, 0.012, rgba(0.97, 0.95, 0.90)),
    ("plastic_cup", "Plastic party cup", 0.042, 0.110, 0.002, 0.02, rgba(0.85, 0.10, 0.15)),
    ("glass_tumbler", "Glass tumbler", 0.036, 0.110, 0.004, 0.25, rgba(0.80, 0.90, 0.95, 0.5)),
    ("travel_mug", "Travel mug", 0.043, 0.120, 0.005, 0.30, rgba(0.25, 0.25, 0.28)),
    ("tea_cup", "Tea cup", 0.045, 0.080, 0.004, 0.20, rgba(0.95, 0.95, 0.85)),
    ("beaker", "Lab beaker", 0.035, 0.100, 0.003, 0.12, rgba(0.85, 0.92, 0.97, 0.5)),
    ("measuring_cup", "Measuring cup", 0.044, 0.090, 0.004, 0.15, rgba(0.90, 0.95, 0.97, 0.6)),
    ("shaker_cup", "Shaker cup", 0.040, 0.115, 0.003, 0.10, rgba(0.30, 0.75, 0.40)),
    ("steel_cup", "Steel cup", 0.037, 0.090, 0.002, 0.15, rgba(0.75, 0.75, 0.78)),
]
for id, name, r, h, w, m, col in cups:
    add(id, name, "cup", *container("cup", r, h, w), ["pour"], col, friction=0.7, mass=m)

bowls = [
    ("bowl", "Bowl", 0.090, 0.060, 0.006, 0.40, rgba(0.95, 0.95, 0.95)),
    ("bowl_small", "Small bowl", 0.075, 0.050, 0.005, 0.25, rgba(0.30, 0.60, 0.80)),
    ("bowl_large", "Large bowl", 0.110, 0.070, 0.006, 0.60, rgba(0.85, 0.75, 0.55)),
    ("cereal_bowl", "Cereal bowl", 0.080, 0.055, 0.005, 0.30, rgba(0.90, 0.85, 0.30)),
    ("salad_bowl", "Salad bowl", 0.120, 0.080, 0.007, 0.80, rgba(0.60, 0.40, 0.25)),
    ("mixing_bowl", "Steel mixing bowl", 0.100, 0.080, 0.003, 0.35, rgba(0.78, 0.78, 0.80)),
    ("soup_bowl", "Soup bowl", 0.085, 0.065, 0.006, 0.35, rgba(0.80, 0.30, 0.25)),
    ("plastic_basin", "Plastic basin", 0.120, 0.060, 0.003, 0.20, rgba(0.40, 0.70, 0.40)),
    ("dessert_bowl", "Dessert bowl", 0.070, 0.045, 0.004, 0.15, rgba(0.95, 0.80, 0.85)),
]
for id, name, r, h, w, m, col in bowls:
    add(id, name, "bowl", *container("bowl", r, h, w, segments=12), ["pour"], col, friction=0.7, mass=m)

# ---------------------------------------------------------------- irregular (convex hulls)
def extrude_y(profile_xz, width):
    return hull([[x, s * width / 2, z] for (x, z) in profile_xz for s in (-1, 1)])

def extrude_z(profile_xy, height):
    return hull([[x, y, z] for (x, y) in profile_xy for z in (0.0, height)])

def dome(rx, ry, rz, n=12, m=4):
    # Rectangular foot (4 vertices), then rings up to the top.
    pts = [[sx * 0.9 * rx * math.cos(math.pi / 4), sy * 0.9 * ry * math.sin(math.pi / 4), 0.0] for sx in (-1, 1) for sy in (-1, 1)]
    for j in range(m):
        phi = (math.pi / 2) * j / m
        z = max(rz * math.sin(phi), 0.003)
        for k in range(n):
            a = 2 * math.pi * k / n
            pts.append([rx * math.cos(phi) * math.cos(a), ry * math.cos(phi) * math.sin(a), z])
    pts.append([0.0, 0.0, rz])
    return hull(pts)

ang = math.radians(40)
tri = math.sqrt(3) / 2 * 0.05
irregular = [
    ("wedge", "Wedge block", extrude_y([(0, 0), (0.08, 0), (0, 0.04)], 0.05), 600, rgba(0.90, 0.60, 0.20)),
    ("door_stop", "Rubber door stop", extrude_y([(0, 0), (0.12, 0), (0.12, 0.005), (0, 0.035)], 0.04), 1100, rgba(0.25, 0.25, 0.25)),
    ("cheese_wedge", "Cheese wedge", extrude_z([(0, 0)] + [(0.10 * math.cos(-ang / 2 + ang * t / 2), 0.10 * math.sin(-ang / 2 + ang * t / 2)) for t in range(3)], 0.05), 1100, rgba(0.98, 0.85, 0.35)),
    ("hex_prism", "Hexagonal prism", lying([(-0.04, 0.03, 0.03), (0.04, 0.03, 0.03)], n=6), 600, rgba(0.30, 0.70, 0.70)),
    ("pent_prism", "Pentagonal prism", lying([(-0.03, 0.035, 0.035), (0.03, 0.035, 0.035)], n=5), 600, rgba(0.70, 0.30, 0.70)),
    ("tri_prism", "Triangular prism", hull([[x, y, z] for x in (-0.05, 0.05) for (y, z) in ((-0.025, 0), (0.025, 0), (0, tri))]), 600, rgba(0.90, 0.30, 0.30)),
    ("pyramid_frustum", "Pyramid frustum", hull([[sx * 0.035, sy * 0.035, 0] for sx in (-1, 1) for sy in (-1, 1)] + [[sx * 0.015, sy * 0.015, 0.06] for sx in (-1, 1) for sy in (-1, 1)]), 600, rgba(0.40, 0.60, 0.90)),
    ("pyramid", "Square pyramid", hull([[sx * 0.035, sy * 0.035, 0] for sx in (-1, 1) for sy in (-1, 1)] + [[0, 0, 0.06]]), 600, rgba(0.85, 0.75, 0.30)),
    ("tetra_block", "Tetrahedron", hull([[0.08 / math.sqrt(3) * math.cos(a), 0.08 / math.sqrt(3) * math.sin(a), 0] for a in (0, 2 * math.pi / 3, 4 * math.pi / 3)] + [[0, 0, 0.08 * math.sqrt(2 / 3)]]), 600, rgba(0.50, 0.80, 0.40)),
    ("octagonal_bar", "Octagonal bar", lying([(-0.06, 0.022, 0.022), (0.06, 0.022, 0.022)], n=8), 700, rgba(0.60, 0.45, 0.30)),
    ("trapezoid_block", "Trapezoid block", extrude_y([(0, 0), (0.09, 0), (0.07, 0.04), (0.02, 0.04)], 0.05), 600, rgba(0.30, 0.50, 0.30)),
    ("computer_mouse", "Computer mouse", dome(0.055, 0.03, 0.035), 400, rgba(0.15, 0.15, 0.18)),
    ("half_sphere", "Half sphere", dome(0.035, 0.035, 0.035, n=16, m=5), 500, rgba(0.95, 0.50, 0.50)),
    ("river_stone", "River stone", dome(0.045, 0.03, 0.02, n=14, m=4), 2600, rgba(0.55, 0.55, 0.52)),
    ("rock", "Rock", hull([[0.03, 0.004, 0], [-0.022, 0.024, 0], [-0.028, -0.018, 0], [0.014, -0.03, 0], [0.008, 0.03, 0.006],
                           [0.035, 0.01, 0.02], [0.0, 0.035, 0.025], [-0.03, 0.0, 0.03], [0.0, -0.032, 0.022], [0.01, 0.005, 0.05], [-0.01, 0.015, 0.045]]), 2600, rgba(0.45, 0.42, 0.40)),
]
for id, name, (g, s), dens, col in irregular:
    add(id, name, "irregular", g, s, SMALL, col, friction=0.8, density=dens)

catalog = {
    "format_version": 1,
    "seed_objects": {"grasp": "cube", "pour": "cup", "lift": "box", "handover": "coke_can"},
    "seed_bowl": "bowl",
    "objects": objs,
}

def dump(obj):
    # Top-level keys one per line; each list entry is an object with one field per line and
    # values (geometry, colours, points) kept on one line so the file diffs well.
    def v(x):
        return json.dumps(x, separators=(", ", ": "))
    lines = ["{"]
    keys = list(obj.keys())
    for i, k in enumerate(keys):
        end = "," if i + 1 < len(keys) else ""
        val = obj[k]
        if isinstance(val, list) and val and isinstance(val[0], dict):
            lines.append(f'  "{k}": [')
            for j, e in enumerate(val):
                lines.append("    {")
                ek = list(e.keys())
                for m, f in enumerate(ek):
                    lines.append(f'      "{f}": {v(e[f])}' + ("," if m + 1 < len(ek) else ""))
                lines.append("    }" + ("," if j + 1 < len(val) else ""))
            lines.append("  ]" + end)
        else:
            lines.append(f'  "{k}": {v(val)}{end}')
    lines.append("}")
    return "\n".join(lines) + "\n"

open(f"{OUT}/objects.json", "w").write(dump(catalog))

# ---------------------------------------------------------------- environments
envs = [
    # name, height, friction, table color, background, light dir, intensity, light color
    ("lab_default", 0.75, 1.0, rgba(0.60, 0.45, 0.30), rgba(0.85, 0.85, 0.88), [-0.3, 0.2, -1.0], 1.0, [1.0, 1.0, 1.0]),
    ("oak_table_daylight", 0.74, 0.9, rgba(0.70, 0.52, 0.32), rgba(0.75, 0.85, 0.95), [0.5, -0.3, -0.8], 1.2, [1.0, 0.98, 0.92]),
    ("white_laminate_office", 0.73, 0.6, rgba(0.93, 0.93, 0.92), rgba(0.80, 0.80, 0.78), [0.0, 0.0, -1.0], 0.9, [0.95, 0.97, 1.0]),
    ("black_steel_workshop", 0.78, 0.5, rgba(0.15, 0.15, 0.17), rgba(0.45, 0.45, 0.48), [-0.6, 0.4, -0.7], 0.8, [1.0, 0.90, 0.75]),
    ("rubber_mat_warehouse", 0.80, 1.5, rgba(0.25, 0.28, 0.25), rgba(0.55, 0.52, 0.48), [0.2, 0.6, -0.8], 0.7, [1.0, 0.95, 0.85]),
    ("marble_kitchen", 0.76, 0.7, rgba(0.88, 0.87, 0.85), rgba(0.95, 0.92, 0.85), [-0.2, -0.5, -0.85], 1.1, [1.0, 0.95, 0.88]),
    ("walnut_dim_evening", 0.72, 1.1, rgba(0.40, 0.27, 0.18), rgba(0.25, 0.22, 0.30), [0.7, 0.1, -0.5], 0.5, [1.0, 0.80, 0.60]),
    ("green_felt_cool_light", 0.70, 1.3, rgba(0.10, 0.45, 0.25), rgba(0.60, 0.70, 0.80), [0.0, -0.7, -0.7], 0.9, [0.85, 0.90, 1.0]),
    ("blue_plastic_bright", 0.75, 0.8, rgba(0.20, 0.40, 0.75), rgba(0.98, 0.98, 0.98), [0.3, 0.3, -0.9], 1.4, [1.0, 1.0, 1.0]),
    ("bamboo_sunset", 0.77, 1.0, rgba(0.85, 0.72, 0.45), rgba(0.95, 0.70, 0.50), [-0.8, -0.2, -0.4], 0.8, [1.0, 0.75, 0.55]),
    ("concrete_overcast", 0.79, 1.2, rgba(0.55, 0.55, 0.53), rgba(0.70, 0.72, 0.75), [0.1, 0.1, -1.0], 0.6, [0.90, 0.92, 0.95]),
    ("red_linoleum_spotlight", 0.71, 0.9, rgba(0.65, 0.15, 0.12), rgba(0.10, 0.10, 0.12), [0.0, 0.0, -1.0], 1.6, [1.0, 0.97, 0.90]),
]
PLAIN = {"kind": "plain"}
tex = lambda kind, size, contrast: {"kind": kind, ("size" if kind == "checker" else "scale"): size, "contrast": contrast}
# Per environment, in the order above: table texture (metres), background texture (radians of
# view direction), ambient share of the light.
looks = [
    (tex("wood", 0.04, 0.25), PLAIN, 0.35),
    (tex("wood", 0.03, 0.35), tex("noise", 0.6, 0.15), 0.40),
    (PLAIN, tex("noise", 0.3, 0.10), 0.45),
    (tex("noise", 0.05, 0.30), tex("checker", 0.35, 0.25), 0.25),
    (tex("checker", 0.05, 0.20), tex("noise", 0.8, 0.30), 0.30),
    (tex("noise", 0.08, 0.25), tex("checker", 0.2, 0.15), 0.40),
    (tex("wood", 0.025, 0.45), PLAIN, 0.20),
    (tex("noise", 0.01, 0.10), tex("noise", 1.0, 0.20), 0.30),
    (PLAIN, PLAIN, 0.50),
    (tex("wood", 0.015, 0.30), tex("noise", 0.5, 0.25), 0.30),
    (tex("noise", 0.03, 0.35), tex("noise", 0.4, 0.20), 0.45),
    (tex("checker", 0.1, 0.30), PLAIN, 0.15),
]
env_list = []
for i, ((name, h, fr, tc, bg, d, inten, lc), (tt, bt, amb)) in enumerate(zip(envs, looks)):
    look = {"table_color": tc, "table_texture": tt, "background_color": bg, "background_texture": bt,
            "lighting": {"direction": d, "intensity": inten, "color": lc}, "ambient": amb}
    env_list.append({"id": i, "name": name, "table_height_m": h, "table_friction": fr, "look": look})
open(f"{OUT}/environments.json", "w").write(dump({"format_version": 1, "environments": env_list}))

from collections import Counter
print(len(objs), Counter(o["category"] for o in objs))
