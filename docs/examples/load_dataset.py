"""Load an lcdepth dataset (docs/datasets.md) with numpy and json only.

    python load_dataset.py DATASET_DIR [--verify]

Prints every scene's arrays; with --verify, also checks every file's size and SHA-256
against manifest.json.
"""
import hashlib
import json
import sys
from pathlib import Path

import numpy as np


def load_manifest(root):
    """The dataset's manifest.json as a dict."""
    m = json.loads((Path(root) / "manifest.json").read_text())
    if m["format"] != "lcdepth-dataset" or m["version"] != 1:
        raise ValueError(f"{root}: not an lcdepth-dataset manifest of version 1")
    return m


def load_scene(root, scene):
    """One scene (an entry of manifest["scenes"]) as numpy arrays and its stack.json."""
    d = Path(root) / scene["dir"]
    return {
        # (K, H, W, 3) or (K, H, W), uint8 or uint16: the frames in capture order.
        "frames": np.load(d / "npy" / "frames.npy"),
        # (K,) float32: exact in-focus depth of each frame (m); stack.json has float64.
        "focus_distance_m": np.load(d / "npy" / "focus_distance_m.npy"),
        # (H, W) float32: ground-truth depth z along the optical axis (m), inf = no surface.
        "depth_m": np.load(d / "npy" / "depth.npy"),
        # All-in-focus image, like one frame.
        "aif": np.load(d / "npy" / "aif.npy"),
        "stack": json.loads((d / "stack" / "stack.json").read_text()),
    }


def verify(root, manifest):
    """Checks every listed file; returns the number of files checked."""
    n = 0
    for scene in manifest["scenes"]:
        for f in scene["files"]:
            data = (Path(root) / f["path"]).read_bytes()
            if len(data) != f["bytes"] or hashlib.sha256(data).hexdigest() != f["sha256"]:
                raise ValueError(f"{f['path']}: differs from the manifest")
            n += 1
    return n


if __name__ == "__main__":
    root = sys.argv[1] if len(sys.argv) > 1 else "datasets/example"
    manifest = load_manifest(root)
    print(f"{root}: {len(manifest['scenes'])} of {manifest['count']} scenes, seed {manifest['seed']}")
    for scene in manifest["scenes"]:
        s = load_scene(root, scene)
        z = s["depth_m"][np.isfinite(s["depth_m"])]
        kinds = ", ".join(o["name"] for o in scene["objects"])
        print(
            f"scene {scene['index']}: frames {s['frames'].shape} {s['frames'].dtype}, "
            f"depth {z.min():.4f}..{z.max():.4f} m, focus {s['focus_distance_m'][0]:.4f}"
            f"..{s['focus_distance_m'][-1]:.4f} m, objects: {kinds}"
        )
    if "--verify" in sys.argv:
        print(f"{verify(root, manifest)} files match the manifest")
