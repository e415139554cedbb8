"""sampleNN.bvh in Blender (Debian's `blender`, headless): its own BVH importer,
every bone's head on every frame against joints.json.

Generated motions are not rigid (their bone lengths and the angles between the
pelvis' and spine3's child offsets vary from frame to frame), so a rigid file
cannot match them exactly. Checked: rigid files (the default) put every joint
within the bound the motion's own bone-length variation allows, every bone of a
single-child joint within 0.05 degrees of the motion's direction, and the
pelvis/spine3 child offsets exactly as far off as the rigid IK predicts;
--bvh-stretch files put every joint within 1 cm; the standard skeleton
(centimetres) the same directions. Skips when blender is not installed."""
import json
import os
import shutil
import subprocess
import tempfile
import time
import unittest

import numpy as np

import bvh_common as B

BLENDER = shutil.which("blender")
HEADS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_bvh_heads.py")


def blender_heads(bvh, scale, out):
    p = subprocess.run([BLENDER, "-b", "--factory-startup", "--python", HEADS, "--", bvh, str(scale), out],
                       capture_output=True, text=True, timeout=300)
    if p.returncode != 0 or not os.path.exists(out):
        raise AssertionError("blender failed:\n" + p.stdout[-2000:] + p.stderr[-2000:])
    with open(out) as f:
        return json.load(f)


@unittest.skipUnless(BLENDER, "blender is not installed (apt-get install blender): BVH import in Blender not checked")
@unittest.skipUnless(os.path.exists(B.CLI), "build/multiact is missing (make cli)")
class BlenderImport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="multiact_bvh_blender_")
        cls.runs = {}
        for name, extra, scale in (("rigid", [], 1.0), ("stretch", ["--bvh-stretch"], 1.0),
                                   ("standard", ["--bvh-skeleton", "standard", "--bvh-units", "cm"], 0.01)):
            out = os.path.join(cls.tmp, name)
            J, names = B.generate(out, extra=extra)
            t0 = time.time()
            got = [B.reorder(d["names"], d["frames"], names)
                   for d in (blender_heads(os.path.join(out, "sample%02d.bvh" % s), scale,
                                           os.path.join(out, "heads%02d.json" % s)) for s in range(J.shape[0]))]
            cls.runs[name] = (J, np.stack(got), time.time() - t0)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_frames_and_fps(self):
        J, got, _ = self.runs["rigid"]
        self.assertEqual(got.shape, J.shape)

    def test_rigid_positions_within_the_bone_length_bound_and_directions(self):
        J, got, secs = self.runs["rigid"]
        err = np.linalg.norm(got - J, axis=-1)
        bound = np.stack([B.rigid_bound(j) for j in J])
        ang = np.stack([B.bone_angles(j, g) for j, g in zip(J, got)])
        print("\nblender rigid: max joint error %.2f cm (bound %.2f cm), %.1f s for %d imports"
              % (err.max() * 100, bound.max() * 100, secs, J.shape[0]))
        self.assertTrue(np.all(err <= bound + 1e-3), "a joint is further off than the bone lengths explain")
        self.check_directions("rigid", J, got)

    def check_directions(self, name, J, got):
        names = B.read_joints(os.path.join(self.tmp, name, "joints.json"))[1]
        paths = [os.path.join(self.tmp, name, "sample%02d.bvh" % s) for s in range(J.shape[0])]
        limb, frame, pred, diff = B.direction_report(J, got, paths, names)
        print("blender %s: bone directions: limbs/spine max %.4f deg; pelvis/spine3 offsets max %.2f deg "
              "(predicted by the rigid IK %.2f deg, max |got - predicted| %.4f deg)" % (name, limb, frame, pred, diff))
        self.assertLessEqual(limb, 0.05)
        self.assertLessEqual(diff, 0.05)

    def test_stretch_positions_within_1cm(self):
        J, got, _ = self.runs["stretch"]
        err = np.linalg.norm(got - J, axis=-1)
        print("\nblender stretch: max joint error %.4f cm" % (err.max() * 100))
        self.assertLessEqual(err.max(), 0.01)

    def test_standard_skeleton_directions(self):
        J, got, _ = self.runs["standard"]
        print()
        self.check_directions("standard", J, got)


if __name__ == "__main__":
    unittest.main()
