#!/usr/bin/env python3
"""Writes a rig for Aravis's fake cameras (512 x 512, 8-bit, linear) from the
bundled sample rig. Usage: fake_camera_rig.py SAMPLES_DIR OUT.json STEPS"""
import json
import sys

samples, out, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
rig = json.load(open(samples + "/rig/virtual_rig.json"))
rig["camera"].update(width=512, height=512, fx=1300.0, fy=1300.0, cx=255.5, cy=255.5, bit_depth=8)
rig["trajectory"]["steps"] = steps
rig["exposures_s"] = [0.0002, 0.0008]
del rig["virtual"]
json.dump(rig, open(out, "w"))
