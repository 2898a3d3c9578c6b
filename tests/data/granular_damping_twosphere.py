"""Two-sphere oblique collisions with LAMMPS pair_style granular, one per damping model;
dumps every step of atoms' x, v, omega, f, torque (%.17g) into granular_damping_twosphere.json."""
import json, os, subprocess, sys
LMP = os.environ.get("LMP", "/tmp/fibermech-venv/bin/lmp")
# (name, pair_coeff, law: spring, k_n, k_t, damping model, eta_n0 or restitution e, x_gamma_t, mu, limit_damping)
E, NU = 1.0e4, 0.3
KN_MAT = 4.0 / 3.0 * E / (2.0 * (1.0 - NU * NU))          # 4/3 E*, E* = E/(2(1 - nu^2))
KT_MAT = 8.0 * E / (4.0 * (2.0 - NU) * (1.0 + NU))        # 8 G*,  G* = E/(4(2 - nu)(1 + nu))
CASES = [
  ("velocity", "hooke 1000.0 20.0 tangential linear_history 300.0 1.0 0.5 damping velocity",
   ("hooke", 1000.0, 300.0, "velocity", 20.0, 1.0, 0.5, False)),
  ("mass_velocity", "hooke 1000.0 40.0 tangential linear_history 300.0 0.5 0.5 damping mass_velocity limit_damping",
   ("hooke", 1000.0, 300.0, "mass_velocity", 40.0, 0.5, 0.5, True)),
  ("viscoelastic", "hertz 2000.0 80.0 tangential mindlin 600.0 0.5 0.3 damping viscoelastic",
   ("hertz", 2000.0, 600.0, "viscoelastic", 80.0, 0.5, 0.3, False)),
  ("tsuji_hertz_material", "hertz/material 1.0e4 0.5 0.3 tangential mindlin NULL 1.0 0.5 damping tsuji",
   ("hertz", KN_MAT, KT_MAT, "tsuji", 0.5, 1.0, 0.5, False)),
  ("tsuji_hooke", "hooke 1000.0 0.3 tangential linear_history 300.0 1.0 0.5 damping tsuji limit_damping",
   ("hooke", 1000.0, 300.0, "tsuji", 0.3, 1.0, 0.5, True)),
]
DT, STEPS, EVERY = 1e-4, 1000, 10
out = {"source": "LAMMPS 22 Jul 2025 (PyPI lammps==2025.7.22.4.0), pair_style granular, fix nve/sphere; deck written by tests/data/granular_damping_twosphere.py; kn/kt of hertz/material are 4/3 E* and 8 G* as LAMMPS mixes them",
       "dt": DT, "steps": STEPS, "every": EVERY, "cases": []}
for name, coeff, law in CASES:
    deck = f"""units lj
atom_style sphere
boundary f f f
region box block -5 5 -5 5 -5 5
create_box 1 box
create_atoms 1 single 0.0 0.0 0.0
create_atoms 1 single 0.90 0.2 -0.05
set atom 1 diameter 1.0 density 1.0
set atom 2 diameter 0.8 density 1.5
velocity all set 0 0 0
set atom 1 vx 1.5 vy 0.2 vz -0.1
set atom 2 vx -2.0 vy -0.4 vz 0.3
set atom 1 omega 0.5 -3.0 2.0
set atom 2 omega -1.0 4.0 0.5
pair_style granular
pair_coeff * * {coeff}
comm_modify vel yes
neighbor 0.3 bin
neigh_modify every 1 delay 0 check no
fix 1 all nve/sphere
timestep {DT}
dump d all custom {EVERY} atoms.dump id mass radius x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz
dump_modify d format float %.17g sort id
thermo 100
run {STEPS}
"""
    open("in.case", "w").write(deck)
    subprocess.run([LMP, "-in", "in.case", "-log", "none", "-screen", "none"], check=True,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    frames = []
    lines = open("atoms.dump").read().split("\n")
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k+1]); n = int(lines[k+3]); cols = lines[k+8].split()[2:]
            atoms = []
            for a in range(n):
                vals = dict(zip(cols, lines[k+9+a].split()))
                g = lambda *ks: [float(vals[c]) for c in ks]
                atoms.append({"id": int(vals["id"]), "mass": float(vals["mass"]), "radius": float(vals["radius"]),
                              "x": g("x","y","z"), "v": g("vx","vy","vz"), "omega": g("omegax","omegay","omegaz"),
                              "f": g("fx","fy","fz"), "torque": g("tqx","tqy","tqz")})
            frames.append({"step": step, "atoms": atoms}); k += 9 + n
        else:
            k += 1
    keys = ("spring", "kn", "kt", "damping", "coefficient", "tangential_damping_ratio", "friction", "limit_damping")
    out["cases"].append({"name": name, "pair_coeff": coeff, **dict(zip(keys, law)), "deck": deck, "frames": frames})
json.dump(out, open(sys.argv[1] if len(sys.argv) > 1 else "granular_damping_twosphere.json", "w"), indent=0)
print("ok")
