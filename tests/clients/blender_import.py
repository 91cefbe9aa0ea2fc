"""Run by Blender's Python (PyPI bpy, .venv-blender): import a .glb and report what Blender made of it as JSON.

Usage: python blender_import.py FILE.glb FPS REPORT.json

Blender turns glTF seconds into frames at the scene's frame rate, so the scene is set to the file's FPS first
(as docs/gltf.md tells users to do).
"""

import json
import sys

import bpy

path, fps, report = sys.argv[1], int(sys.argv[2]), sys.argv[3]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = fps
bpy.context.scene.render.fps_base = 1.0
bpy.ops.import_scene.gltf(filepath=path)
scene = bpy.context.scene
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
meshes = [o for o in scene.objects if o.type == "MESH"]
skinned = [o for o in meshes if any(m.type == "ARMATURE" for m in o.modifiers)]
out = {"fps": scene.render.fps / scene.render.fps_base, "armatures": [], "meshes": len(meshes),
       "skinned": [{"vertex_groups": len(o.vertex_groups), "colors": len(o.data.color_attributes),
                    "vertices": len(o.data.vertices)} for o in skinned],
       "frame_start": scene.frame_start, "frame_end": scene.frame_end}
for arm in armatures:
    action = arm.animation_data.action if arm.animation_data else None
    entry = {"name": arm.name, "bones": [b.name for b in arm.data.bones],
             "frame_range": list(action.frame_range) if action else None, "tail": [], "root": []}
    if action:
        start, end = action.frame_range
        tail = next(b for b in arm.pose.bones if b.name.endswith("spine15"))
        root = next(b for b in arm.pose.bones if b.name.endswith("root"))
        for f in range(int(start), int(end) + 1, 3):
            scene.frame_set(f)
            entry["tail"].append([list(map(float, (arm.matrix_world @ tail.matrix).col[c][:3])) for c in (1, 3)])
            entry["root"].append(list(map(float, (arm.matrix_world @ root.matrix).col[3][:3])))
    out["armatures"].append(entry)
with open(report, "w") as fh:
    json.dump(out, fh)
