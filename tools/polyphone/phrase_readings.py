#!/usr/bin/env python3
"""Builds lipcore/data/phrase_readings.bin: the readings of polyphonic characters in a large
list of words and set phrases, a feature of the learned polyphone disambiguator
(lipcore/src/text/disambig.rs: "a listed phrase around the character reads it so").

For every phrase of 2 to 4 Han characters (one reading per character) and every character of it
that the model decides (a character marked in the CPP dev split: its characters only, none of
its readings) and that has more than one reading over the whole list, the key
FNV-1a-64(b"lp" + phrase UTF-8 + [position] + reading ASCII), folded to 32 bits (high ^ low),
as `disambig::phrase_key` computes it. Format: `LPR1`, u32 n, n u32 keys ascending,
little-endian; the same inputs give the same bytes. With `--tsv` in place of the output path,
prints the phrases kept instead (`PHRASE<TAB>r1 r2 …`, tone-numbered pinyin, neutral tone 5,
ü as v).

Source: `large_pinyin` of phrase-pinyin-data (mozillazg, MIT), as shipped in the PyPI package
pypinyin-dict 0.9.0 (`pypinyin_dict/phrase_pinyin_data/large_pinyin_*.py`, MIT; the licence is
in lipcore/data/LICENSE-phrase-readings.txt): about 400,000 words and set phrases with their readings.
Kept: phrases of 2 to 4 Han characters with one reading per character, in code-point order.

Usage (from the repository root):
    pip download pypinyin-dict==0.9.0 --no-deps -d /tmp/pd && unzip -q -d /tmp/pd /tmp/pd/*.whl
    python3 tools/polyphone/phrase_readings.py /tmp/pd/pypinyin_dict/phrase_pinyin_data \
        lipcore/data/phrase_readings.bin ../shared/data/cpp/dev.sent
"""

import ast
import collections
import pathlib
import struct
import sys
import unicodedata

TONES = {"\u0304": "1", "\u0301": "2", "\u030c": "3", "\u0300": "4"}


def numbered(syllable):
    """`zhōng` → `zhong1`, `lǜ` → `lv4`, `ba` → `ba5`."""
    tone = "5"
    out = []
    for c in unicodedata.normalize("NFD", syllable):
        if c in TONES:
            tone = TONES[c]
        elif c == "\u0308":
            out[-1] = "v"
        else:
            out.append(c)
    return "".join(out) + tone


def han(c):
    return 0x3400 <= ord(c) <= 0x9FFF or 0x20000 <= ord(c) <= 0x3FFFF


def key(phrase, position, reading):
    """disambig::phrase_key."""
    h = 0xCBF29CE484222325
    for b in b"lp" + phrase.encode("utf-8") + bytes([position]) + reading.encode("ascii"):
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return (h >> 32) ^ (h & 0xFFFFFFFF)


def main():
    folder = pathlib.Path(sys.argv[1])
    phrases = {}
    for path in sorted(folder.glob("large_pinyin_*.py")):
        text = path.read_text(encoding="utf-8")
        start = text.index("{")
        end = text.index("\n}", start) + 2
        phrases.update(ast.literal_eval(text[start:end]))
    kept = []
    for phrase in sorted(phrases):
        readings = phrases[phrase]
        if not 2 <= len(phrase) <= 4 or not all(han(c) for c in phrase):
            continue
        if len(readings) != len(phrase) or any(len(r) != 1 for r in readings):
            continue
        syllables = [numbered(r[0]) for r in readings]
        if not all(s[:-1].isascii() and s[:-1].isalpha() for s in syllables):
            continue
        kept.append((phrase, syllables))
    if sys.argv[2] == "--tsv":
        for phrase, syllables in kept:
            print(f"{phrase}\t{' '.join(syllables)}")
        return
    counts = collections.defaultdict(collections.Counter)
    for phrase, syllables in kept:
        for c, s in zip(phrase, syllables):
            counts[c][s] += 1
    # The characters the model decides: those marked in the CPP dev split (its characters
    # only, not its readings).
    decided = set()
    for line in open(sys.argv[3], encoding="utf-8"):
        parts = line.split("\u2581")
        if len(parts) == 3 and parts[1]:
            decided.add(parts[1][0])
    keys = sorted(
        {
            key(phrase, i, s)
            for phrase, syllables in kept
            for i, (c, s) in enumerate(zip(phrase, syllables))
            if c in decided and len(counts[c]) > 1
        }
    )
    with open(sys.argv[2], "wb") as out:
        out.write(b"LPR1" + struct.pack("<I", len(keys)))
        out.write(struct.pack(f"<{len(keys)}I", *keys))


main()
