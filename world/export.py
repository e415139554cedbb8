"""Lays the trained world models out as a real release would be (MDM save/ folder with args.json,
a Hugging Face DistilBERT folder, HumanML3D Mean/Std, T2M finest.tar + glove files + evaluator
statistics) and converts them with weights_converter/convert.py, the same command a user runs on
the public checkpoints.

    /usr/bin/python3 world/export.py --work build/world --type f16 \
        --demo models/demo.mact --eval models/eval.mact
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CONVERT = os.path.join(ROOT, "weights_converter", "convert.py")


def copy(src, dst):
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    shutil.copyfile(src, dst)


def run(cmd):
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", default="build/world")
    ap.add_argument("--type", default="f16", choices=["f32", "f16", "bf16", "q8_0"])
    ap.add_argument("--eval-type", default="f32", choices=["f32", "f16", "bf16", "q8_0"])
    ap.add_argument("--mdm", default=None, help="the MDM training folder (default WORK/mdm2, else WORK/mdm)")
    ap.add_argument("--eval-dir", default=None, help="the evaluator training folder (default WORK/eval)")
    ap.add_argument("--demo", default=os.path.join(ROOT, "models", "demo.mact"))
    ap.add_argument("--eval", default=os.path.join(ROOT, "models", "eval.mact"))
    a = ap.parse_args()
    w = a.work
    rel = os.path.join(w, "release")
    mdm = a.mdm or next(d for d in (os.path.join(w, "mdm2"), os.path.join(w, "mdm"))
                        if os.path.exists(os.path.join(d, "model.pt")))
    with open(os.path.join(mdm, "args.json")) as f:
        args = json.load(f)
    save = os.path.join(rel, "save", "world_trans_dec_%d_bert" % args["latent_dim"])
    ckpt = os.path.join(save, "model%09d.pt" % args["num_steps"])
    copy(os.path.join(mdm, "model.pt"), ckpt)
    copy(os.path.join(mdm, "args.json"), os.path.join(save, "args.json"))
    bert = os.path.join(rel, "distilbert-world-uncased")
    if os.path.isdir(bert):
        shutil.rmtree(bert)
    shutil.copytree(os.path.join(w, "text", "distilbert"), bert)
    for n in ("Mean.npy", "Std.npy"):
        copy(os.path.join(w, n), os.path.join(rel, "dataset", "HumanML3D", n))
    e = a.eval_dir or os.path.join(w, "eval")
    copy(os.path.join(e, "t2m", "text_mot_match", "model", "finest.tar"),
         os.path.join(rel, "t2m", "text_mot_match", "model", "finest.tar"))
    for n in ("our_vab_data.npy", "our_vab_words.pkl", "our_vab_idx.pkl"):
        copy(os.path.join(e, "glove", n), os.path.join(rel, "glove", n))
    for n in ("t2m_mean.npy", "t2m_std.npy"):
        copy(os.path.join(e, n), os.path.join(rel, "dataset", n))
    for p in (a.demo, a.eval):
        os.makedirs(os.path.dirname(os.path.abspath(p)), exist_ok=True)
    py = sys.executable
    run([py, CONVERT, "mdm", "--mdm", ckpt, "--bert", bert,
         "--mean", os.path.join(rel, "dataset", "HumanML3D", "Mean.npy"),
         "--std", os.path.join(rel, "dataset", "HumanML3D", "Std.npy"),
         "--type", a.type, "--name", "multiact-world-demo", "-o", a.demo])
    run([py, CONVERT, "t2m", "--ckpt", os.path.join(rel, "t2m", "text_mot_match", "model", "finest.tar"),
         "--glove", os.path.join(rel, "glove"), "--mean", os.path.join(rel, "dataset", "t2m_mean.npy"),
         "--std", os.path.join(rel, "dataset", "t2m_std.npy"), "--type", a.eval_type,
         "--name", "multiact-world-evaluator", "-o", a.eval])
    for p in (a.demo, a.eval):
        print("%s: %.2f MB" % (p, os.path.getsize(p) / 1e6))
    print("total with the vocab: %.2f MB" % ((os.path.getsize(a.demo) + os.path.getsize(a.eval) + os.path.getsize(
        os.path.join(ROOT, "models", "vocab", "bert-base-uncased-vocab.txt"))) / 1e6))


if __name__ == "__main__":
    main()
