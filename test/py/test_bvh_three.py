"""sampleNN.bvh in three.js: BVHLoader under Node parses it, an AnimationMixer plays
the clip (as three.js's own BVH example does) and every bone's world position on
every frame is compared with joints.json, with the checks of test_bvh_blender.py
(rigid files: the bone-length bound, exact limb directions, the pelvis/spine3
offsets as the rigid IK predicts; both skeletons, metres and centimetres).

--bvh-stretch files are not checked here: BVHLoader adds a joint's position
channels to its OFFSET, while Blender (and MotionBuilder) take them as the joint's
translation (docs/motion_export.md §4). Needs node and `npm install three` in
build/node (not committed); skips without them."""
import json
import os
import shutil
import subprocess
import tempfile
import time
import unittest

import numpy as np

import bvh_common as B

NODE = shutil.which("node")
MODULES = os.environ.get("MULTIACT_THREE_MODULES", os.path.join(B.BUILD, "node", "node_modules"))
HAVE_THREE = os.path.exists(os.path.join(MODULES, "three", "examples", "jsm", "loaders", "BVHLoader.js"))
SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "three_bvh_positions.mjs")


def three_positions(bvh, out):
    p = subprocess.run([NODE, SCRIPT, MODULES, bvh, out], capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        raise AssertionError("node/three.js failed: " + p.stderr[-2000:])
    with open(out) as f:
        return json.load(f)


@unittest.skipUnless(NODE and HAVE_THREE, "node or three.js missing (cd build/node && npm install three): "
                     "BVHLoader not checked")
@unittest.skipUnless(os.path.exists(B.CLI), "build/multiact is missing (make cli)")
class ThreeBVHLoader(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="multiact_bvh_three_")
        cls.runs = {}
        for name, extra, scale in (("rigid", [], 1.0), ("standard", ["--bvh-skeleton", "standard", "--bvh-units", "cm"], 0.01)):
            out = os.path.join(cls.tmp, name)
            J, names = B.generate(out, extra=extra)
            t0 = time.time()
            got = []
            for s in range(J.shape[0]):
                d = three_positions(os.path.join(out, "sample%02d.bvh" % s), os.path.join(out, "three%02d.json" % s))
                got.append(B.reorder(d["names"], d["frames"], names) * scale)
            cls.runs[name] = (J, names, np.stack(got), time.time() - t0)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def check(self, name):
        J, names, got, secs = self.runs[name]
        self.assertEqual(got.shape, J.shape)
        err = np.linalg.norm(got - J, axis=-1)
        paths = [os.path.join(self.tmp, name, "sample%02d.bvh" % s) for s in range(J.shape[0])]
        limb, frame, pred, diff = B.direction_report(J, got, paths, names)
        print("\nthree.js %s: max joint error %.2f cm; bone directions: limbs/spine max %.4f deg, pelvis/spine3 "
              "offsets max %.2f deg (predicted %.2f, max |got - predicted| %.4f deg); %.1f s for %d files"
              % (name, err.max() * 100, limb, frame, pred, diff, secs, J.shape[0]))
        self.assertLessEqual(limb, 0.05)
        self.assertLessEqual(diff, 0.05)
        return err

    def test_rigid_motion_skeleton(self):
        err = self.check("rigid")
        bound = np.stack([B.rigid_bound(j) for j in self.runs["rigid"][0]])
        self.assertTrue(np.all(err <= bound + 1e-3), "a joint is further off than the bone lengths explain")

    def test_standard_skeleton_centimetres(self):
        self.check("standard")


if __name__ == "__main__":
    unittest.main()
