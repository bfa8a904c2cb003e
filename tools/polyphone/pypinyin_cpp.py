#!/usr/bin/env python3
"""pypinyin's reading of the marked polyphone of the CPP dev split, on the same fixed split as
`lipcore/examples/cpp_eval.rs` (sentence k held out when k % 5 == 4).

Usage: python3 tools/polyphone/pypinyin_cpp.py DEV.sent DEV.lb [held|train|all]
Prints: `split sentences toneful% toneless%` (pypinyin's default style, Style.TONE3 with
neutral tone 5 and u: → v, as the benchmark labels; heteronym off).
"""
import sys

from pypinyin import Style, lazy_pinyin, __version__


def main():
    sent, lb = sys.argv[1], sys.argv[2]
    split = sys.argv[3] if len(sys.argv) > 3 else "held"
    sents = open(sent, encoding="utf-8").read().split("\n")
    labels = open(lb, encoding="utf-8").read().split("\n")
    n = toneful = toneless = 0
    for k, (s, label) in enumerate(zip(sents, labels)):
        if not s:
            continue
        held = k % 5 == 4
        if (split == "held" and not held) or (split == "train" and held):
            continue
        target = s.index("▁")
        text = s.replace("▁", "")
        # One syllable per character, so the index is the target's.
        got = lazy_pinyin(text, style=Style.TONE3, neutral_tone_with_five=True,
                          errors=lambda x: ["?"] * len(x))
        got = got[target].replace("ü", "v") if target < len(got) else "?"
        expected = label.strip().replace("u:", "v")
        n += 1
        toneful += got == expected
        toneless += got.rstrip("012345") == expected.rstrip("012345")
    print(f"{split}\t{n}\t{100 * toneful / n:.2f}\t{100 * toneless / n:.2f}\tpypinyin {__version__}")


if __name__ == "__main__":
    main()
