"""docs/img/bvh_blender.png: one frame of sampleNN.bvh as Blender renders it headless
(tools/bvh_render_blender.py, Workbench) next to the same frame of the CLI's filmstrip.

    /usr/bin/python3 tools/bvh_figure.py [--cli build/multiact] [--out docs/img/bvh_blender.png]

Needs blender and python3-pil."""
import argparse
import os
import subprocess
import tempfile

from PIL import Image, ImageDraw

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "multiact"))
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "demo.mact"))
    ap.add_argument("--prompt", default="a person walks backward while waving his right hand")
    ap.add_argument("--key", type=int, default=2, help="filmstrip key frame (0..5)")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "img", "bvh_blender.png"))
    a = ap.parse_args()
    T, keys, W, H = 120, 6, 240, 320
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([a.cli, "generate", "--model", a.model, "--frames", str(T), "--seed", "10", "--threads", "2",
                        "--out", tmp, a.prompt], check=True, capture_output=True)
        frame = round(a.key * (T - 1) / (keys - 1))  # the filmstrip's key frame index
        render = os.path.join(tmp, "blender.png")
        subprocess.run(["blender", "-b", "--factory-startup", "--python",
                        os.path.join(ROOT, "tools", "bvh_render_blender.py"), "--",
                        os.path.join(tmp, "sample00.bvh"), str(frame), render, str(W), str(H)],
                       check=True, capture_output=True)
        strip = Image.open(os.path.join(tmp, "filmstrip.png")).convert("RGB")
        panel = strip.crop((a.key * W, 0, (a.key + 1) * W, H))
        bl = Image.open(render).convert("RGB")
        fig = Image.new("RGB", (2 * W, H + 22), (255, 255, 255))
        fig.paste(panel, (0, 22))
        fig.paste(bl, (W, 22))
        d = ImageDraw.Draw(fig)
        d.text((6, 5), "filmstrip.png, frame %d" % frame, fill=(30, 30, 30))
        d.text((W + 6, 5), "sample00.bvh in Blender 3.4", fill=(30, 30, 30))
        fig = fig.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        os.makedirs(os.path.dirname(a.out), exist_ok=True)
        fig.save(a.out, optimize=True)
        print("%s: frame %d, %d bytes" % (a.out, frame, os.path.getsize(a.out)))


if __name__ == "__main__":
    main()
