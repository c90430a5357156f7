"""Checks a 3MF written by jawcad with independent implementations: Python's zipfile (CRC-32 of
every entry) and ElementTree (the model XML), and prints the vertex and triangle counts.

    cargo run -p jawcad-meshio --example fuzz_seeds -- fuzz/corpus
    .venv/bin/python tools/reference/meshio_3mf_check.py fuzz/corpus/fuzz_3mf/good.3mf
"""

import sys
import zipfile
import xml.etree.ElementTree as ET

NS = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
z = zipfile.ZipFile(sys.argv[1])
assert z.testzip() is None, "CRC mismatch"
names = z.namelist()
assert {"[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"} <= set(names), names
ET.fromstring(z.read("[Content_Types].xml"))
ET.fromstring(z.read("_rels/.rels"))
model = ET.fromstring(z.read("3D/3dmodel.model"))
assert model.get("unit") == "millimeter"
v = model.findall(f".//{NS}vertex")
t = model.findall(f".//{NS}triangle")
print(f"entries {names}; vertices {len(v)}; triangles {len(t)}; first vertex {v[0].attrib}")
