#!/usr/bin/env python3
"""How lipcore's two polyphone models combine, on the CPP dev split: the averaged perceptron's
5-fold cross-validated scores (train_polyphone's DUMP) against g2pM's BiLSTM, the figures behind
disambig.rs's OWN_WEIGHT and FLOOR. Runs the BiLSTM itself (numpy, g2pM's own pickles), over the
sentences exactly as CPP gives them.

    rm -f /tmp/dump.tsv
    CV5=1 DUMP=/tmp/dump.tsv cargo run -p lipcore --release --example train_polyphone -- \\
        ../shared/data/cpp/dev.sent ../shared/data/cpp/dev.lb /tmp/model.bin
    /tmp/venv/bin/python tools/polyphone/ensemble.py /tmp/g2pm/g2pM ../shared/data/cpp/dev.sent \\
        ../shared/data/cpp/dev.lb /tmp/dump.tsv

(g2pM unpacked as in g2pm_weights.py.) Prints each model's accuracy alone, how many lines each
misses, and the combination's on the training part's folds (k % 5 != 4, where the constants
are chosen), on the held-out fifth and on all of dev, for each weight, temperature and floor.
The candidates here are the perceptron's and g2pM's CC-CEDICT readings (lipcore uses the
`pinyin` crate's readings and the BiLSTM's best instead, see disambig.rs), so lipcore's own
figure (`cpp_eval`, five folds) differs a little.
"""
import math
import os
import pickle
import sys

import numpy as np


def bilstm(pkg):
    load = lambda n: pickle.load(open(os.path.join(pkg, n), "rb"))
    sd = {k: v.astype(np.float64) for k, v in load("np_ckpt.pkl").items()}
    ci, c2i, ced = load("char2idx.pkl"), load("class2idx.pkl"), load("digest_cedict.pkl")

    def lstm(xs, sfx):
        wih, whh = sd["lstm.weight_ih_l0" + sfx], sd["lstm.weight_hh_l0" + sfx]
        b = sd["lstm.bias_ih_l0" + sfx] + sd["lstm.bias_hh_l0" + sfx]
        h, c, out = np.zeros(32), np.zeros(32), []
        for x in xs:
            z = wih @ x + whh @ h + b
            sg = lambda v: 1 / (1 + np.exp(-v))
            c = sg(z[32:64]) * c + sg(z[0:32]) * np.tanh(z[64:96])
            h = sg(z[96:128]) * np.tanh(c)
            out.append(h)
        return out

    def probs(sent, t):
        ids = [ci["시"]] + [ci.get(ch, ci["<UNK>"]) for ch in sent] + [ci["끝"]]
        xs = [sd["embedding.weight"][i] for i in ids]
        fw, bw = lstm(xs, ""), lstm(xs[::-1], "_reverse")[::-1]
        h = np.concatenate([fw[t + 1], bw[t + 1]])
        h0 = np.maximum(sd["logit_layer.0.weight"] @ h + sd["logit_layer.0.bias"], 0)
        logits = sd["logit_layer.2.weight"] @ h0 + sd["logit_layer.2.bias"]
        cands = [p for p in ced.get(sent[t], []) if p in c2i]
        if not cands:
            return {}
        lg = np.array([logits[c2i[p]] for p in cands])
        pr = np.exp(lg - lg.max())
        return {p.replace("u:", "v"): float(x) for p, x in zip(cands, pr / pr.sum())}

    return probs


def main():
    if len(sys.argv) != 5:
        sys.exit("usage: ensemble.py G2PM_PACKAGE_DIR DEV.sent DEV.lb DUMP.tsv")
    probs = bilstm(sys.argv[1])
    sents = open(sys.argv[2], encoding="utf-8").read().split("\n")
    rows = []
    for line in open(sys.argv[4], encoding="utf-8"):
        k, ch, gold, pred, sysr, dec, sc = line.rstrip("\n").split("\t")
        ours = {r: float(v) for r, v in (t.rsplit(":", 1) for t in sc.split(" "))}
        s = sents[int(k)]
        gp = probs(s.replace("▁", ""), s.index("▁"))
        rows.append((int(k), gold, pred, sysr, dec == "true", ours, gp))

    def lsm(d, t):
        m = max(d.values())
        z = math.log(sum(math.exp((v - m) / t) for v in d.values()))
        return {r: (v - m) / t - z for r, v in d.items()}

    def acc(a, t, floor, sel):
        ok = n = 0
        for k, gold, pred, sysr, dec, ours, gp in rows:
            if not sel(k):
                continue
            n += 1
            best = sysr
            if dec:
                lo = lsm(ours, t)
                lg = {r: math.log(max(p, 1e-9)) for r, p in gp.items()}
                score = lambda r: a * lo.get(r, floor) + (1 - a) * lg.get(r, floor)
                best = max(sorted(set(lo) | set(lg)), key=lambda r: (score(r), r == sysr))
            ok += best == gold
        return 100 * ok / max(n, 1)

    ours_wrong = {k for k, gold, pred, *_ in rows if pred != gold}
    net_wrong = {k for k, gold, _, _, _, _, gp in rows if not gp or max(gp, key=gp.get) != gold}
    n = len(rows)
    print(f"{n} lines: perceptron {100 - 100 * len(ours_wrong) / n:.2f} %, "
          f"BiLSTM {100 - 100 * len(net_wrong) / n:.2f} %; missed by the perceptron "
          f"{len(ours_wrong)}, by the BiLSTM {len(net_wrong)}, by both {len(ours_wrong & net_wrong)}")
    print("weight temperature floor: training-part folds / held-out fifth / all")
    for t in [2.0, 4.0, 8.0]:
        for floor in [-3.0, -7.0]:
            for a in [0.3, 0.4, 0.5, 0.6, 0.7]:
                print(f"{a} {t} {floor}: {acc(a, t, floor, lambda k: k % 5 != 4):.2f} / "
                      f"{acc(a, t, floor, lambda k: k % 5 == 4):.2f} / "
                      f"{acc(a, t, floor, lambda k: True):.2f}")


if __name__ == "__main__":
    main()
