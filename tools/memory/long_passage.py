#!/usr/bin/env python3
"""Writes a long scenario: the `passage` scenario (47 s) repeated N times, with its audio and
syllable timing shifted to match, into DIR (text, WAV and timing of our own scenario only).

    long_passage.py N DIR   ->  DIR/long.toml, DIR/long.wav, DIR/long.json
"""
import json
import pathlib
import re
import sys
import wave

reps, out = int(sys.argv[1]), pathlib.Path(sys.argv[2])
src = pathlib.Path(__file__).resolve().parents[2] / "scenarios"
toml = (src / "passage.toml").read_text()
text = re.search(r'^text = "(.*)"$', toml, re.M).group(1)
timing = json.loads((src / "audio/passage.json").read_text())
with wave.open(str(src / "audio/passage.wav")) as w:
    params, frames = w.getparams(), w.readframes(w.getnframes())
duration = params.nframes / params.framerate
out.mkdir(parents=True, exist_ok=True)
shifted = [
    {"text": e["text"], "start_s": e["start_s"] + r * duration,
     "end_s": min(e["end_s"], duration) + r * duration}
    for r in range(reps) for e in timing
]
(out / "long.json").write_text(json.dumps(shifted))
with wave.open(str(out / "long.wav"), "wb") as o:
    o.setparams(params)
    o.writeframes(frames * reps)
(out / "long.toml").write_text(
    toml.replace(text, text * reps)
    .replace("audio/passage.wav", "long.wav")
    .replace("audio/passage.json", "long.json")
    .replace('name = "passage"', 'name = "long"')
)
print(f"{reps * duration:.0f} s of speech in {out / 'long.toml'}")
