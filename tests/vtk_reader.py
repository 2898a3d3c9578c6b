"""Reads fibermech's .pvd/.vtp files back with VTK's own XML readers (run by tests/vtk_reader.rs).

Usage: python vtk_reader.py SPEC.json

SPEC: {"pvd": path, "frames": [{"file": name relative to the pvd, "time": t,
        "points": n, "verts": n, "lines": n,
        "values": [{"data": "point"|"cell", "name": array, "tuple": k, "value": [..]}]}]}
A value may give "reduce": "min"|"max"|"sum" (over all tuples, per component) instead of
"tuple", and a relative "tolerance" (default 0: exact, as both encodings carry every bit).
"frames" may list only some of the pvd's files when "pvd_frames" gives their number.
Every listed file is read with vtkXMLPolyDataReader. Exits non-zero with a message on the first mismatch or reader error; prints "ok" otherwise.
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

import vtk


class ErrorCatcher:
    """Collects the error events a VTK reader raises (readers report errors, they do not throw)."""

    def __init__(self):
        self.messages = []

    def __call__(self, caller, event):
        self.messages.append(f"{caller.GetClassName()}: {event}")


def read_polydata(path):
    reader = vtk.vtkXMLPolyDataReader()
    errors = ErrorCatcher()
    reader.AddObserver("ErrorEvent", errors)
    reader.SetFileName(path)
    reader.Update()
    if errors.messages or reader.GetErrorCode() != 0:
        sys.exit(f"{path}: the VTK reader reported {errors.messages or reader.GetErrorCode()}")
    return reader.GetOutput()


def check(condition, message):
    if not condition:
        sys.exit(message)


def main():
    with open(sys.argv[1]) as f:
        spec = json.load(f)
    pvd = spec["pvd"]
    folder = os.path.dirname(pvd)

    # The collection as ParaView's PVD reader reads it (VTK's Python wheel has no .pvd reader):
    # a Collection of DataSet elements, each a time and a file relative to the .pvd, in order.
    root = ET.parse(pvd).getroot()
    check(root.get("type") == "Collection", f"{pvd}: VTKFile type is {root.get('type')}")
    datasets = root.find("Collection").findall("DataSet")
    listed = [(float(d.get("timestep")), d.get("file")) for d in datasets]
    expected = [(frame["time"], frame["file"]) for frame in spec["frames"]]
    if "pvd_frames" in spec:
        check(len(listed) == spec["pvd_frames"], f"{pvd} lists {len(listed)} frames")
        times = [t for t, _ in listed]
        check(times == sorted(set(times)), f"{pvd}: times not increasing: {times}")
        check(all(e in listed for e in expected), f"{pvd} lists {listed}, expected {expected}")
    else:
        check(listed == expected, f"{pvd} lists {listed}, expected {expected}")

    for frame in spec["frames"]:
        path = os.path.join(folder, frame["file"])
        data = read_polydata(path)
        counts = {
            "points": data.GetNumberOfPoints(),
            "verts": data.GetNumberOfVerts(),
            "lines": data.GetNumberOfLines(),
        }
        for what, found in counts.items():
            check(found == frame[what], f"{path}: {found} {what}, expected {frame[what]}")
        check(
            data.GetNumberOfCells() == frame["verts"] + frame["lines"],
            f"{path}: {data.GetNumberOfCells()} cells",
        )
        for v in frame["values"]:
            arrays = data.GetPointData() if v["data"] == "point" else data.GetCellData()
            array = arrays.GetArray(v["name"])
            check(array is not None, f"{path}: no {v['data']} array {v['name']}")
            if "reduce" in v:
                tuples = [array.GetTuple(k) for k in range(array.GetNumberOfTuples())]
                reduce = {"min": min, "max": max, "sum": sum}[v["reduce"]]
                got = [reduce(t[c] for t in tuples) for c in range(array.GetNumberOfComponents())]
                where = v["reduce"]
            else:
                got = list(array.GetTuple(v["tuple"]))
                where = v["tuple"]
            tolerance = v.get("tolerance", 0.0)
            close = len(got) == len(v["value"]) and all(
                abs(g - e) <= tolerance * abs(e) if tolerance > 0 else g == e
                for g, e in zip(got, v["value"])
            )
            check(close, f"{path}: {v['name']}[{where}] = {got}, expected {v['value']} (rel. tol. {tolerance})")
    print("ok")


if __name__ == "__main__":
    main()
