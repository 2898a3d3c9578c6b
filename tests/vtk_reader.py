"""Reads fibermech's .pvd/.vtp files back with VTK's own XML readers (run by tests/vtk_reader.rs).

Usage: python vtk_reader.py SPEC.json

SPEC: {"pvd": path, "frames": [{"file": name relative to the pvd, "time": t,
        "points": n, "verts": n, "lines": n,
        "values": [{"data": "point"|"cell", "name": array, "tuple": k, "value": [..]}]}]}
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
            got = list(array.GetTuple(v["tuple"]))
            # Exact: both encodings carry every bit of a double.
            check(
                got == v["value"],
                f"{path}: {v['name']}[{v['tuple']}] = {got}, expected {v['value']}",
            )
    print("ok")


if __name__ == "__main__":
    main()
