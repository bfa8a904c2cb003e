#!/usr/bin/env python3
"""Writes lipcore/data/g2pm_bilstm.bin: the character BiLSTM of g2pM 0.1.2.5 (Kakao Brain,
Apache-2.0; trained by its authors on the CPP benchmark's training split), in the layout
lipcore/src/text/bilstm.rs reads. Only the network is taken: its character vocabulary, its
reading classes and its weights. g2pM's CC-CEDICT digest (digest_cedict.pkl) is not used.

    pip download g2pM==0.1.2.5 --no-deps -d /tmp/g2pm && unzip -q -d /tmp/g2pm /tmp/g2pm/*.whl
    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install numpy   # the pickles hold numpy arrays
    /tmp/venv/bin/python tools/polyphone/g2pm_weights.py /tmp/g2pm/g2pM lipcore/data/g2pm_bilstm.bin

Layout (little-endian): b"LGM1"; u32 V (vocabulary), D (embedding), H (hidden per direction),
F (first dense layer), C (classes); u32 indices of <UNK>, the start and the end token; V pairs
(u32 code point, u32 index) sorted by code point (the single characters of the vocabulary);
u32 byte length and the classes' readings, one per line in index order (ü written v); then f32
arrays: the embedding (V x D), and for the forward and then the backward direction the input
weights (4H x D), the recurrent weights (4H x H), the two biases summed (4H), gates in
PyTorch's order i, f, g, o; the first dense layer (F x 2H) and its bias (F); the output layer
(C x F) and its bias (C). Deterministic: the same package gives the same bytes.
"""
import os
import pickle
import struct
import sys

import numpy as np


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: g2pm_weights.py G2PM_PACKAGE_DIR OUT.bin")
    pkg, out = sys.argv[1], sys.argv[2]
    load = lambda name: pickle.load(open(os.path.join(pkg, name), "rb"))
    sd = load("np_ckpt.pkl")
    char2idx = load("char2idx.pkl")
    class2idx = load("class2idx.pkl")
    emb = sd["embedding.weight"]
    v, d = emb.shape
    h = sd["lstm.weight_hh_l0"].shape[1]
    f = sd["logit_layer.0.weight"].shape[0]
    c = sd["logit_layer.2.weight"].shape[0]
    assert len(char2idx) == v and len(class2idx) == c
    specials = [char2idx["<UNK>"], char2idx["시"], char2idx["끝"]]
    pairs = sorted(
        (ord(ch), i) for ch, i in char2idx.items() if len(ch) == 1 and ch not in "시끝"
    )
    classes = [None] * c
    for reading, i in class2idx.items():
        classes[i] = reading.replace("u:", "v")
    text = "\n".join(classes).encode("utf-8")
    parts = [b"LGM1", struct.pack("<5I", v, d, h, f, c), struct.pack("<3I", *specials)]
    parts.append(struct.pack("<I", len(pairs)))
    parts += [struct.pack("<2I", cp, i) for cp, i in pairs]
    parts += [struct.pack("<I", len(text)), text]
    arrays = [emb]
    for sfx in ["", "_reverse"]:
        arrays += [
            sd["lstm.weight_ih_l0" + sfx],
            sd["lstm.weight_hh_l0" + sfx],
            sd["lstm.bias_ih_l0" + sfx] + sd["lstm.bias_hh_l0" + sfx],
        ]
    arrays += [
        sd["logit_layer.0.weight"],
        sd["logit_layer.0.bias"],
        sd["logit_layer.2.weight"],
        sd["logit_layer.2.bias"],
    ]
    parts += [np.ascontiguousarray(a, dtype="<f4").tobytes() for a in arrays]
    data = b"".join(parts)
    tmp = out + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, out)
    print(f"wrote {out}: {v} characters, {c} classes, {len(data)} bytes")


if __name__ == "__main__":
    main()
