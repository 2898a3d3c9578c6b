"""Writes yarn7_touching_1e5.json: a Kynol 1 + 6 yarn (r = 7 um) 0.1 m long, twist 100 rad/m,
stress-free helices at rho = 2r - delta (delta = 5 nm, below the 1e-3 r overlap the geometry check
accepts as contact), 14286 segments of 7 um per fiber: 100,002 line segments, 18 touching fiber
pairs along the whole length (centre-outer and outer-outer). Run: python3 yarn7_touching.py"""
import json, math

r, length, tau, segments, delta = 7e-6, 0.1, 100.0, 14286, 5e-9
rho = 2 * r - delta
fibers = [{"points": [[0.0, 0.0, length * m / segments] for m in range(segments + 1)],
           "radius": r, "material": "kynol"}]
for k in range(6):
    phase = k * math.pi / 3
    pts = []
    for m in range(segments + 1):
        z = length * m / segments
        pts.append([rho * math.cos(phase + tau * z), rho * math.sin(phase + tau * z), z])
    fibers.append({"points": pts, "radius": r, "material": "kynol"})
with open(__file__.replace("yarn7_touching.py", "yarn7_touching_1e5.json"), "w") as f:
    json.dump({"fibers": fibers}, f)
