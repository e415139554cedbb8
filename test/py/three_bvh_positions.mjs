// Run with Node: parses a BVH with three.js's BVHLoader, plays its clip with an
// AnimationMixer (as three.js's webgl_loader_bvh example does) and writes every
// bone's world position on every frame. Used by test_bvh_three.py.
//   node three_bvh_positions.mjs NODE_MODULES IN.bvh OUT.json
import fs from "fs";
import path from "path";
import { pathToFileURL } from "url";

const [modules, bvhPath, outPath] = process.argv.slice(2);
const url = (p) => pathToFileURL(path.join(modules, p)).href;
const THREE = await import(url("three/build/three.module.js"));
const { BVHLoader } = await import(url("three/examples/jsm/loaders/BVHLoader.js"));

const result = new BVHLoader().parse(fs.readFileSync(bvhPath, "utf8"));
const bones = result.skeleton.bones;
const holder = new THREE.Object3D();
holder.skeleton = result.skeleton;  // the mixer resolves ".bones[name]" through it
holder.add(bones[0]);
const mixer = new THREE.AnimationMixer(holder);
const action = mixer.clipAction(result.clip);
action.setLoop(THREE.LoopOnce, 1);  // the last frame is the clip's end, not a wrap to its start
action.clampWhenFinished = true;
action.play();

const text = fs.readFileSync(bvhPath, "utf8");
const nFrames = parseInt(/Frames:\s*(\d+)/.exec(text)[1], 10);
const frameTime = parseFloat(/Frame Time:\s*([0-9.eE+-]+)/.exec(text)[1]);
const named = bones.filter((b) => b.name && b.name !== "ENDSITE");
const frames = [];
const v = new THREE.Vector3();
for (let f = 0; f < nFrames; f++) {
  mixer.setTime(f * frameTime);
  holder.updateMatrixWorld(true);
  frames.push(named.map((b) => b.getWorldPosition(v).toArray()));
}
fs.writeFileSync(outPath, JSON.stringify({ names: named.map((b) => b.name), frameTime, frames }));
