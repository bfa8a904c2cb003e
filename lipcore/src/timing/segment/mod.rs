//! Audio segmentation: cutting speech into a known number of syllables.
//!
//! The transcript says how many syllables there are, which end in a nasal, which start with a
//! sonorant, and after which the text asks for a pause; the audio says where the speech is.
//!
//! 1. **Features** ([`analyze`], `features.rs`), every [`SegmentationConfig::hop_s`] (5 ms):
//!    the energy of the whole signal (each frame's variance, so a DC offset is not sound); of
//!    a low band (60 Hz – [`SegmentationConfig::low_band_hz`], where vowels and sonorants are
//!    loud and fricatives and closures are not); and of a high band (above
//!    [`SegmentationConfig::high_band_hz`]: frication, and the upper formants that glides and
//!    vowels have and nasal murmurs lack), the two bands smoothed over 25 ms; all in dB. A
//!    **voicing** track: the peak of the normalised autocorrelation of the band under 600 Hz,
//!    decimated to 2 kHz, over F0 periods of 50–420 Hz (a low or creaky voice to a child's)
//!    past the first zero crossing, over 25 ms every 10 ms (a cheap YIN-like F0 detector),
//!    with the pitch band's noise floor taken out of the two windows' energies (as spectral
//!    subtraction does: additive noise pulls a vowel's correlation down by `s / (1 + s)` at
//!    local SNR `s`; a window under twice the floor is left alone, so noise stays unvoiced).
//!    An **adaptive noise floor**: the quietest 20 ms within
//!    [`SegmentationConfig::floor_window_s`] (minimum statistics, so it follows hum, hiss,
//!    room tone and level drift; digital silence left out), raised to the quietest 100 ms
//!    within twice that window where that is 2–4 dB higher (a fluctuating noise — babble, an
//!    old record's crackle — dips far under its level over 20 ms, hardly over 100 ms; a
//!    steady one's two minima lie within a dB or two, and raising the floor by that loses
//!    the weakest initials) and, where
//!    it lies 2–12 dB over the 20 ms minimum, to the clip's *background*, the quietest tenth
//!    of its 100 ms stretches (the noise's typical level in a clip with a little lead-in and
//!    tail; under white or pink noise it is the minimum, near enough, and left out; in a clip
//!    cut to its speech it is speech, far over the silence of its closures, and left out);
//!    and the local speech level (the loudest 20 ms within
//!    [`SegmentationConfig::level_window_s`], which the clip's start and end do not cut
//!    short: there the window lies wholly inside the clip). A band's own floor (the
//!    pitch band's, the high band's) is its mean over the frames within 3 dB of that floor:
//!    a band's own minimum would read several dB under its typical level. The **high band's
//!    SNR** over 15 ms against its floor shows frication that noise under 2.5 kHz hides from
//!    the whole signal's energy.
//! 2. **Speech and non-speech** (`speech.rs`): speech is a stretch above the *edge* threshold
//!    (4 dB over the local floor) that somewhere exceeds the *core* one (8 dB, or 15 % of the
//!    floor-to-peak range, and no less than [`SegmentationConfig::background_db`] under the
//!    local speech level: quieter voiced sound is other talkers) and that holds at least
//!    [`SegmentationConfig::min_voiced_s`] of continuous voicing — every Mandarin syllable has
//!    a voiced nucleus; breaths, clicks, lip smacks, keyboard and mouse noise do not — or lies
//!    within [`SegmentationConfig::attach_s`] of such a stretch (a voiceless initial). Between
//!    two such stretches a loud stretch voiced with hysteresis (reaching the voicing
//!    threshold and holding above 0.75 of it: a rough vowel, a vowel under noise) is speech
//!    too; before the first and after the last, where breaths and clicks are, voicing must be
//!    clear. A dip under the edge that stays voiced is weak speech, not a gap, and a flicker
//!    under it shorter than [`SegmentationConfig::min_gap_s`] does not cut a weak fricative
//!    from its vowel. Where the floor is within [`SegmentationConfig::masking_range_db`] of
//!    the speech, sustained frication (the high band 3 dB over its floor for 25 ms or more;
//!    a click is shorter) is speech as well. The first and last speech frames bound the
//!    utterance (before and after is leading and trailing non-speech), but no further than
//!    100 ms out from the first and last *strong* frames of the whole speech (8 dB over the
//!    floor and within 15 dB of the local speech level, inside 100 ms — a vowel's length —
//!    within 13 dB of it: babble and a room's reverberant tail keep rising over the edge
//!    before and after the speech, and other talkers reach near the speech's level only for
//!    a moment; a stretch of babble without a strong frame, cut from the speech by a dip, is
//!    left out whole; so is a voiced stretch at either end, cut from the rest by a dip, that
//!    is 8 dB under the speech within 0.4 s of it over 100 ms and never clearly voiced for
//!    80 ms: other talkers, not the speaker's weak first or last syllable); silent stretches
//!    inside it are *gaps*.
//! 3. **Boundary candidates** (`candidates.rs`):
//!    - every gap, read as a pause (the syllable before ends at its start, the next starts at
//!      its end) and, when shorter than [`SegmentationConfig::pause_min_s`], also as a stop
//!      closure inside speech (the next syllable starts at its start: the closure belongs to
//!      the stop that follows, as in forced alignment); a pause-length gap up to
//!      [`SegmentationConfig::closure_max_s`] where the floor is within
//!      [`SegmentationConfig::masking_range_db`] of the speech is read as a closure too, but
//!      only before an obstruent initial where the text has no pause (a closure and the
//!      frication or aspiration the noise hides: forced aligners give both to the syllable);
//!    - every valley of the low band between two vowel-like peaks (a consonant between two
//!      nuclei; a small peak deep inside a valley, 6 dB under the nuclei on both sides and
//!      less than 4 dB over the valley around it, is a ripple, not a nucleus, and does not
//!      split it), placed where the energy falls fastest into it — where the consonant
//!      begins — or, when the fall only reaches halfway (in dB) 10 ms or more later, there (a
//!      vowel that fades before its closure); after a nasal coda followed by a glide or a
//!      vowel, where the high band first rises out of the dark nasal murmur instead, and
//!      followed by a nasal or liquid (m n l r), midway between the fall and that rise (the
//!      coda and the onset share the valley);
//!    - every voiceless break between two voiced nuclei (a voiceless initial), placed where
//!      the voicing stops, where no gap or valley already marks it;
//!    - evenly spaced fallbacks in stretches with none, so any syllable count can be placed;
//!    - a split in the middle of every stretch between candidates
//!      [`SegmentationConfig::split_min_fraction`] mean syllables long or longer, which costs
//!      [`SegmentationConfig::split_cost`] to use: where a weak initial sinks under noise, two
//!      syllables share one visible nucleus, and without a place between them the programme
//!      would push the phrase's last syllables across its pause into the next phrase and
//!      shift every syllable after by one (SPPAS `f2_P7` in white noise at 10 dB,
//!      `examples/timing_real.rs`: its phrase onsets' p90 495 → 40 ms);
//!    - for a nasal or liquid onset (m n l r) between vowels, which in fast speech often
//!      leaves no valley of the low band (a nasal murmur is as loud there as the vowel), the
//!      steepest point of a fall of the high band against the low band
//!      ([`SegmentationConfig::sonorant_fall_db`] over
//!      [`SegmentationConfig::sonorant_fall_s`]) while the low band holds and the voice goes
//!      on: the oral tract closing or narrowing takes the upper formants away. Offered where
//!      no gap, valley or voicing break is near, after the fallbacks are placed, and usable
//!      only by a boundary before such an onset (elsewhere the same fall is a vowel's
//!      formants moving, and swallowing it costs nothing), so other initials are unaffected.
//! 4. **Dynamic programming** (`programme.rs`) chooses the `N − 1` boundaries in order,
//!    minimising a log-normal duration prior around each syllable's expected length (the
//!    speech's length shared by weight, neutral tones shorter, a syllable before a pause or at
//!    the end [`SegmentationConfig::final_lengthening`] times longer), plus a penalty for each
//!    candidate a syllable swallows (in proportion to a valley's depth; more for a gap; a
//!    pause-length gap inside a syllable is effectively forbidden), plus a cost for a punctuation boundary that is not a pause and for a pause
//!    where the text has none. Punctuation pauses thus land on silent stretches when there
//!    are any (a comma with no pause in the audio is reported as a diagnostic), and long
//!    unpunctuated silences become pauses. Boundary `j` is only looked for within a band of
//!    syllables around where the mean rate puts it, and a syllable within
//!    [`SegmentationConfig::max_duration_factor`] mean lengths.
//! 5. **Assessment** (`assess.rs`): each syllable's confidence (the strength of its two
//!    boundaries' evidence, its voiced nucleus, its length against the expected one), and
//!    diagnostics naming the time where the audio and the text disagree: far too few voiced
//!    nuclei for the text, a stretch of speech one syllable cannot explain, speech before the
//!    first or after the last syllable, a text that cannot be fitted at all.
//!
//! A syllable after a pause or the leading silence starts when the sound resumes: a stop's
//! closure after silence is itself silence. When the programme has no solution (far more
//! syllables than the speech can hold) the speech is split in proportion to the weights.
//!
//! The work is linear in the audio (four filters per sample, the F0 track on a 2 kHz copy)
//! plus the banded programme over a few candidates per syllable.
//!
//! **Accuracy** (absolute syllable-onset error, median / p90):
//! - espeak-ng Mandarin (`tests/data/speech`, exact boundaries from the synthesizer; see its
//!   README; `tests/segmentation.rs`): 4.5 / 9.8 ms on the development set, 4.5 / 9.0 ms on
//!   the held-out set (4.5 / 9.5 ms together, 481 syllables; 4.3 / 9.8 and 4.4 / 9.4 before
//!   the speech map read the low band's SNR, [`Features::level_db`]: a few of the set's clips
//!   carry a steady noise floor within 30 dB of the speech).
//! - The same 481 syllables degraded (`tests/timing_robustness.rs`, generated in the test):
//!   white noise at 20 / 10 / 5 dB SNR 5.5 / 19, 3.9 / 24, 4.0 / 64 ms; pink 3.0 / 15,
//!   3.6 / 20, 4.0 / 40 ms (at 5 dB white 4.1 / 73 and pink 4.0 / 45 ms before the split
//!   candidates; white at 5 dB 4.1 / 78 ms before a weak syllable between two
//!   closures was kept under steady noise, `speech::inside_phrases`, 65 ms before a pause
//!   inside a word cost more, [`SegmentationConfig::within_word_pause_cost`]); babble
//!   (four or five other clips of the set summed) 4.2 / 29, 6.0 / 46, 64 / 288 ms (69 / 286
//!   before that cost); a room of RT60 0.3 s 19 / 62 ms, 0.5 s 23 / 78 ms (77 before the
//!   splits), 0.8 s
//!   27 / 105 ms (23 / 78 and 27 / 112 ms before a quiet tail after the speech was cut,
//!   `speech::without_quiet_tails`); telephone band at 8 kHz 5.0 / 16 ms; a breath or
//!   clicks before the first syllable 4.5 / 9.3 and 4.4 / 9.4 ms (no syllable placed in them); a −18 → 0 dB level
//!   ramp 4.7 / 12 ms; 50 Hz hum with a DC offset 4.7 / 13 ms; −40 dBFS peak 4.1 / 11 ms;
//!   +12 dB clipping 4.7 / 9.6 ms; the clip cut to 20 ms around its speech 4.4 / 11 ms.
//!   White and pink noise at 10 and 5 dB were 4.0 / 37, 33 / 151, 3.0 / 26 and 5.0 / 61 ms
//!   before the speech map read the low band's SNR ([`Features::level_db`]: the weaker
//!   initials' vowels and the utterance's edges had vanished under the whole band's floor);
//!   white noise at 20 dB was 2.5 / 16 ms (the low band reaches further into each vowel's
//!   decay, so a closure read as the next syllable's start begins later). So: clean,
//!   level, format and lead-in degradations, white, pink and babble noise down to 10 dB SNR
//!   are within issue 10's bars (10 dB: median ≤ 20 ms, p90 ≤ 50 ms). Babble before or
//!   after the speech is what sets babble's figures: voiced, within 13 dB of the speech over
//!   100 ms, it is taken as a syllable and shifts the others (before the utterance's edges
//!   asked for 100 ms of sound that loud, a moment within 15 dB sufficed: 15 / 290 ms at
//!   10 dB). A stretch of babble cut from the speech by a dip is left out when it is 8 dB
//!   under the speech next to it and never clearly voiced (without that, 7.3 / 92 ms and 13
//!   syllables in the non-speech). Babble joined to the speech without a dip, at the clip's
//!   edge, was compared with a local speech level read from a window the edge cut short,
//!   which held only the speaker's first (last) syllables (6.3 / 70 ms, 8 syllables in the
//!   non-speech, worst 712 ms); read from the full window at the edges, 6.0 / 46 ms, 2
//!   syllables in the non-speech, worst 425 ms (the telephone band's p90 21 → 23 ms, the
//!   level ramp's 11.5 → 12.3 ms with it). What remains there: babble within a few dB of the
//!   threshold where voicing and level over 0.4 s do not tell the talkers apart. At 5 dB of
//!   white noise some weaker initials still vanish under the floor;
//!   reverberation of 0.3 s and more fills the closures and smears the falls into them (the
//!   vowel's tail hides where the consonant begins), and where a closure is filled a boundary
//!   is lost and the syllables after it shift (the lengthening of a phrase's last syllable in
//!   the duration prior, [`SegmentationConfig::final_lengthening`], keeps that shift from
//!   running to the phrase's end: RT60 0.5 s was 25 / 98 ms without it, 0.8 s 41 / 218 ms).
//! - Real human speech, `chao1922` (1922 phonograph, isolated words, hand labels; stop
//!   closures counted with their syllable; `tests/timing_human.rs`): 23.2 / 86 ms on 171
//!   syllables, every syllable inside the speech (21.1 / 86 ms on the even-numbered words of
//!   each recording, 25.3 / 77 ms on the odd ones); 15.2 / 63 ms inside words after a vowel,
//!   where the labels follow a forced aligner's convention (the consonant's start); for a
//!   word's first syllable 56 / 90 ms after an aspirated initial (p t k q c ch), where the
//!   labeller's silence holds the aspiration and the frication (we start at the release, as
//!   an aligner does: a median 56 ms before the label), and 19 / 64 ms after any other;
//!   50 / 101 ms after a nasal coda, where the unlabelled stretch read as the next initial
//!   holds the coda too (the label ends with the vowel; an aligner gives the coda to its own
//!   syllable, as we do). The largest of the rest: a third tone's weak, creaky start 18 dB
//!   and more under the speech, cut from its vowel by a dip, left out as background
//!   (`li3`, 330 ms late), and 300 ms of weak voicing before a `b` taken as its start (`bai4`).
//!   The final lengthening moved three syllables there (two nearer, one 100 ms further).
//!
//! - Real continuous human speech, development clips (not the held-out set: the few public
//!   clips found, outside the repository; `examples/timing_real.rs`, its header says where
//!   they come from): one read sentence aligned by a forced aligner (FlexAligner's
//!   `SP01_001`, 18 syllables, a quiet recording): 13.5 / 54 ms, every syllable inside the
//!   speech. Its last syllable, a creaky third tone 13 dB under the speech level, was cut off
//!   by the strong-frame edge (61 / 182 ms, the last eight syllables a whole syllable early)
//!   before the edges reached over weak nuclei
//!   ([`SegmentationConfig::weak_nucleus_over_floor_db`]). Four read passages (SPPAS's
//!   Mandarin samples, 345 syllables, 16–25 s each) with phrase-level references only (the
//!   start and end of each stretch between pauses, from an energy-based search): phrase
//!   starts 7.9 / 75 ms, ends 26 / 96 ms (10 / 100 and 29 / 111 ms before the sonorant-fall
//!   candidates: in `f2_P7`'s fast 阻断了那里的交通, 170 ms a syllable, na4 and li3 had no
//!   candidate and two syllables were pushed across the next pause; that clip's phrase
//!   starts 130 / 605 → 75 / 130 ms, ends 55 / 1170 → 40 / 85 ms). On the espeak-ng sets
//!   and `chao1922` (isolated words) they change nothing but three rows of the degraded
//!   sweep, each by a little: white noise at 5 dB p90 151 → 153 ms, babble at 5 dB median
//!   77 → 73 ms, pink at 20 dB p90 16.0 → 15.8 ms (the figures above are with them).
//! - **The same real clips in noise** (`timing_real --noise`, seeded white or pink noise at a
//!   given SNR over the reference's speech): the held-out recordings have a noise floor
//!   10–15 dB under the speech, these are quiet. `SP01_001` (every syllable scored) in white
//!   noise at 15 and 10 dB SNR: 18.5 / 37 and 11.5 / 34 ms; in pink noise 18.5 / 59 and
//!   18.5 / 47 ms. The SPPAS passages' phrase starts (white and pink noise at 15 dB, then at
//!   10 dB): 5.0 / 10, 5.0 / 15, 5.0 / 50 and 5.0 / 30 ms; ends 8.0 / 55, 10 / 51,
//!   15 / 46 and 10 / 37 ms. Before the split candidates
//!   ([`SegmentationConfig::split_min_fraction`]) the starts were 5.8 / 11, 5.0 / 43,
//!   5.0 / 890 and 5.0 / 30 ms, 1, 2, 5 and 1 of 33 more than 100 ms off, and the ends
//!   9.1 / 66, 10 / 63, 15 / 312 and 12 / 46 ms: in `f2_P7` and `f5_P9` a weak initial under
//!   the noise left a phrase one boundary short, and its last syllables were pushed across
//!   the pause (SP01_001 and the clean clips do not move). Before that, 5.8 / 25, 10 / 890
//!   and 2, 6 off, ends 9.6 / 78 and 23 / 312 ms before a pause inside a word cost more
//!   ([`SegmentationConfig::within_word_pause_cost`]). Two changes made the rest:
//!   - The speech map reads the low band's SNR where steady noise lies within 30 dB of the
//!     speech ([`Features::level_db`]). Before, white noise hid weak vowels from the whole
//!     band's energy: `SP01_001`'s creaky last syllable at 10 dB stood 2–8 dB over the
//!     floor and 10 dB over the low band's noise, and was lost with its neighbours' closures
//!     (white 114 / 219 and 97 / 197 ms, a closure and a weak affricate inside a word read
//!     as a pause and the syllables before it shifted; SPPAS phrase starts 5.0 / 36,
//!     5.0 / 35, 25 / 635 and 5.0 / 35 ms, 2, 2, 7 and 2 of 33 off). Taking the low band's
//!     SNR only in voiced frames did less (`SP01_001` white at 15 dB 129 / 229 ms). A cost
//!     for a syllable without a voiced nucleus, tried after it, changed almost nothing.
//!   - Before it, the high band's noise power was subtracted under steady noise
//!     ([`Features::high_db`]): white and pink noise filled the high band of the vowels, the
//!     sonorant falls into m n l r and the nasal codas' rises drowned, and whole phrases
//!     moved across a pause (SPPAS phrase starts p90 1020, 111, 635 and 625 ms, 5, 4, 8 and
//!     5 of 33 off). On the espeak-ng sweep the subtraction moved the telephone p90
//!     17.3 → 15.8 ms, pink at 20 dB 15.8 → 15.0, RT60 0.8 s 101 → 112 ms, nothing else
//!     beyond 0.5 ms.
//!
//!   Under noise every dip to the floor is a gap; a comma was read at any of them at
//!   no cost, and the real pause after the phrase's weak last syllable, unpunctuated, cost
//!   only [`SegmentationConfig::unexpected_pause_cost`]. A comma at a gap shorter than a
//!   pause now costs part of [`SegmentationConfig::missing_pause_cost`] (before: p90
//!   495–1145 ms, 6–9 of 33 off). Making the unexpected pause's cost grow with its length
//!   instead fixed some phrases and moved others, at real pauses the text does not mark,
//!   and was not kept. Before steady noise was told from babble
//!   ([`Features::steady_noise`]), the weak last syllables were cut under every noise (pink
//!   96 / 192 and 142 / 262 ms, white 124 / 377 and 147 / 262 ms): the rules that keep other
//!   talkers out of the utterance's ends took them for babble. Before these changes the
//!   espeak-ng set under the same noise was far easier (white at 10 dB 4.0 / 37 ms, against
//!   `SP01_001`'s 97 / 197 ms): real speech has weak, creaky ends and soft consonants that
//!   synthetic speech lacks.
//! - **The same real clips in the telephone band** (`sox` to 8 kHz, `sinc 300-3400`,
//!   outside the repository): `SP01_001` 18.5 / 54 ms, every syllable inside the speech; the
//!   SPPAS passages' phrase starts 9.5 / 85 ms, ends 50 / 111 ms, 3 syllables in the
//!   non-speech. The band takes the room's low rumble off, so the floor falls 10–15 dB and
//!   what a quiet room holds between phrases stands over it. Two rules made these figures
//!   (before: starts 9.5 / 105 ms, `p8`'s p90 955 ms, ends 61 / 285 ms, 5 syllables in the
//!   non-speech); on the wide-band clips, the espeak-ng sets and `chao1922` they change
//!   nothing but the rooms' rows above:
//!   - a breath after a phrase joined the last vowel's decay, 10–20 dB over the floor and
//!     40–45 dB under the speech, and the phrase's last syllable ran on through it: a
//!     stretch's tail 35 dB and more under the local speech level is cut when it lasts
//!     100 ms or more (`speech::without_quiet_tails`);
//!   - an unstressed syllable between two stop closures (咔哒's `ka`, 19 dB under the
//!     speech level) failed the strong-frame test that keeps babble out, the two closures
//!     read as one pause, and the comma's pause moved there, shifting the phrase between by
//!     a syllable: a clearly voiced stretch between two strong ones with gaps shorter than
//!     a pause on both sides is speech (`speech::inside_phrases`).
//!
//!   In noise: the band takes most of `SP01_001`'s weak `yi` and `li` (an `i` keeps little
//!   under 300 Hz but its F0), and noise at 15 dB SNR hid them from the strong test, 7 dB
//!   over the floor: two pauses took their place. Under steady noise the stretch between two
//!   closures need only stand 6 dB over the floor (`speech::inside_phrases`). Noise added
//!   before the band, as a phone hears it (`sox` after the noise): white at 15 dB
//!   23.5 / 224 → 11.5 / 39 ms, pink at 15 dB 26.5 / 219 → 13.5 / 49 ms; white at 10 dB
//!   41.5 / 239 ms, unchanged (`yi` under the floor). Noise added after the band
//!   (`timing_real --noise` on the band-limited clips): white at 15 and 10 dB
//!   31.5 / 209 → 43.5 / 187 and 46.5 / 244 ms, pink 23.5 / 219 → 11.5 / 42 and
//!   41.5 / 244 ms. The SPPAS phrase starts stay at 10 / 53–56 ms with the noise before
//!   the band, and 10 / 56, 10 / 56, 20 / 95 and 10 / 61 ms with it after.
//! - **The same passages without their commas** (`timing_real --no-punctuation`, as ASR
//!   corpora give transcripts): the pauses are found where they are, but which syllable
//!   ends each phrase is the duration prior's and the candidates' to decide, and both are
//!   weak there: a phrase's long last syllable read as two, a slow phrase given too few
//!   syllables, and the shift ran on. Phrase starts 21 / 800 ms, ends 42 / 400 ms (25 / 750
//!   and 42 / 815 ms before the split candidates; 250 / 1103
//!   and 205 / 815 ms before a pause inside a word cost more,
//!   [`SegmentationConfig::within_word_pause_cost`]); telephone band 55 / 610 ms, and with
//!   white or pink noise at 15 dB 40 / 1135 and 40 / 1160 ms. With the commas: 7.9 / 75 ms.
//!   The phrases' speaking rates differ by a quarter (in `f2_P7` 237 against 190 ms a
//!   syllable), but a rate of its own for each stretch between pauses (its duration over its
//!   clear valleys and gaps plus one, which counted the SPPAS phrases' syllables within 2–3)
//!   did not help: halfway between it and the clip's rate, starts p90 750 → 610 ms and ends
//!   815 → 1019 ms; all the way, 116 / 1190 ms. Lengthening the syllable before a pause the
//!   text does not mark, as before its punctuation, changed little either way.
//! - **Spontaneous telephone conversation is far off.** Twelve one-minute excerpts of one
//!   side of Mandarin phone calls (8 kHz; 2,940 syllables; phone boundaries hand-corrected
//!   from a forced aligner, from a study of aligning regional Mandarin; development only, not
//!   committed, see `examples/timing_real.rs`): every syllable count right, but the onsets
//!   1.0 s off at the median (0.4–4.4 s by clip) and 4.2 s at the p90, the error growing
//!   along each clip. The causes seen: heavily reduced syllables (是不是也 in 85 ms, syllables of
//!   20–30 ms in the reference) that leave no nucleus to find, so the duration prior spreads
//!   the text too evenly; voiced sounds in the speaker's pauses (the other caller, breaths,
//!   laughter) taken as syllables; and no punctuation in the transcripts to anchor the
//!   pauses. Silencing the reference pauses brings the median only to 0.6 s: the reduced
//!   syllables dominate. Not changed by the duration prior's weight (1–4). Cut into their 133
//!   stretches between the reference's pauses of 0.4 s or more (4 syllables or more, 0.3 s of
//!   the pause kept at each end: utterances like a read sentence's), the first syllable is
//!   found (6 / 95 ms) but all together lie 136 / 402 ms off: the voice runs on through most
//!   consonants (85–92 % of the speech frames voiced), the valleys between syllables are
//!   shallow, and one reduced syllable the programme gives a normal length shifts those after
//!   it by a syllable. The read speech the figures above are on has little of any of these.
//!
//! The hard cases are a nasal coda before a nasal onset (`zen3 me5`), where nothing in the
//! energy marks the boundary, and boundaries that noise hides.

mod assess;
mod candidates;
mod features;
mod programme;
mod speech;

use serde::{Deserialize, Serialize};

use candidates::{Candidate, Evidence, candidates};
pub use features::{Features, analyze};
use programme::Problem;
use speech::speech_map;

use super::{SourceAudio, Timeline, TimingConfig, TimingError, push_pause, syllable_weight};
use crate::audio::Audio;
use crate::syllable::{Diagnostic, PauseKind, Syllable, Transcript};

/// Tunables of audio segmentation. Tuned on the development half of `tests/data/speech` only.
///
/// Its 45 fields are flat on purpose, as rapier keeps its `IntegrationParameters`: each is one
/// key of `[timing.segmentation]` (`--set timing.segmentation.KEY=…`), documented and tuned one
/// by one, and the stages read them across groups (the noise floor with the voicing test, the
/// candidates with the programme's costs); sub-structs would lengthen every key a user writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationConfig {
    /// Feature frame hop, seconds.
    pub hop_s: f64,
    /// Smoothing window of the low-band energy used for valleys, seconds.
    pub valley_window_s: f64,
    /// Upper edge of the low (vowel) band, Hz.
    pub low_band_hz: f64,
    /// Lower edge of the high (frication) band, Hz.
    pub high_band_hz: f64,
    /// Window of the adaptive noise floor (the quietest 20 ms within it), seconds.
    pub floor_window_s: f64,
    /// The adaptive floor is the window's minimum raised by this much (minimum statistics
    /// under-read a noise's typical level), dB. 0 by default: 3 dB brings the crackly 1922
    /// recordings of `chao1922` from 38 / 101 to 24 / 86 ms (median / p90) but loses weak
    /// consonants under white noise (10 dB SNR median 5 → 66 ms).
    pub floor_bias_db: f64,
    /// Window of the local speech level (the loudest 20 ms within it), seconds.
    pub level_window_s: f64,
    /// Periodicity (0–1) above which a frame is voiced.
    pub voicing_threshold: f64,
    /// A stretch of sound is speech only if it holds this much voicing, seconds (every
    /// Mandarin syllable has a voiced nucleus; breaths, clicks and noise have none).
    pub min_voiced_s: f64,
    /// … or lies within this of voiced speech (a voiceless initial or a devoiced syllable),
    /// seconds.
    pub attach_s: f64,
    /// A voiceless stretch this long between voiced ones is a boundary candidate, seconds.
    pub min_voicing_break_s: f64,
    /// … unless a gap or valley candidate ends within this of it, seconds.
    pub voicing_merge_s: f64,
    /// Penalty for a syllable containing a voiceless break.
    pub voicing_break_penalty: f64,
    /// A nasal or liquid onset (m n l r) without a low-band valley: the high band falling at
    /// least this much against the low band over [`Self::sonorant_fall_s`] is a candidate
    /// for a boundary before such an onset, dB.
    pub sonorant_fall_db: f64,
    /// … over this window, seconds …
    pub sonorant_fall_s: f64,
    /// … while the low band falls no more than this over it (a vowel falling into a closure
    /// loses both bands), dB.
    pub sonorant_low_drop_db: f64,
    /// Speech reaches at least within this of the clip's speech peak level somewhere in
    /// every stretch, dB (quieter voiced sound is background: other talkers, a television).
    pub background_db: f64,
    /// Percentile (0–1) of frame energies taken as the speech peak level.
    pub peak_percentile: f64,
    /// The speech threshold is at least this far above the noise floor, dB.
    pub speech_margin_db: f64,
    /// … and at least this fraction of the floor-to-peak range above the floor.
    pub speech_fraction: f64,
    /// Speech extends from its loud core while the energy stays this far above the floor, dB.
    pub edge_margin_db: f64,
    /// Speech bursts shorter than this are clicks, not speech, seconds.
    pub min_speech_s: f64,
    /// Silent stretches shorter than this inside speech are ignored, seconds.
    pub min_gap_s: f64,
    /// A gap at least this long is a pause that no syllable may contain, seconds.
    pub pause_min_s: f64,
    /// Longest gap that may still be read as the closure of the next syllable's initial
    /// (where the text has no pause and that initial is an obstruent), seconds: a closure and
    /// the frication or aspiration after it, hidden under noise.
    pub closure_max_s: f64,
    /// … and only where the speech's local level is less than this above the noise floor, dB
    /// (the weakest initials, h f and the aspiration of p t k, lie 20–30 dB under the vowels:
    /// with more range than this they show above the floor).
    pub masking_range_db: f64,
    /// Shallowest low-band valley (and smallest swing between peaks and valleys) taken as a
    /// boundary candidate, dB.
    pub valley_min_db: f64,
    /// A nasal coda ends at the first high-band rise at least this fraction (0–1) of the
    /// strongest rise out of its valley.
    pub rise_fraction: f64,
    /// The peaks around a valley must be within this much of the median low-band level of
    /// the speech (vowels), dB.
    pub nucleus_margin_db: f64,
    /// Weight of the squared log-ratio of a syllable's duration to its expected duration.
    pub duration_weight: f64,
    /// A syllable before a pause (punctuation, or the end of the text) is expected this many
    /// times longer than its weight alone says: speakers lengthen the last syllable of a
    /// phrase (its rhyme, by half again or more), and the boundaries are placed with the
    /// phrase's other syllables the shorter for it.
    pub final_lengthening: f64,
    /// Penalty for a syllable containing a short gap.
    pub gap_penalty: f64,
    /// Penalty for a syllable containing a gap of [`Self::pause_min_s`] or more.
    pub pause_penalty: f64,
    /// Penalty per dB of valley depth for a syllable containing a valley.
    pub valley_penalty_per_db: f64,
    /// Cost of a punctuation boundary that is not on a gap. At a gap shorter than
    /// [`Self::pause_min_s`] it costs the part of this by which the gap falls short of a
    /// pause (a 30 ms gap 80 % of it, a pause nothing): under noise every dip to the floor is
    /// a gap, and a comma read at no cost at a short one a syllable before the real pause
    /// moved whole phrases (the SPPAS passages with noise added, `examples/timing_real.rs
    /// --noise`: phrase starts more than 100 ms off, of 33, at white / pink noise of 15 and
    /// 10 dB SNR, 6, 6, 9, 6 → 5, 4, 8, 5; p90 1145, 495, 890, 1020 → 1020, 111, 635, 625
    /// ms; clean 1 either way).
    pub missing_pause_cost: f64,
    /// Cost of a pause where the text has no punctuation.
    pub unexpected_pause_cost: f64,
    /// Further cost of a pause inside a word ([`SyllablePlan::within_word`]): speakers pause
    /// between words. Without it a text without punctuation (a transcript as ASR corpora
    /// give them) let each phrase take a syllable of the next, or give one, wherever the
    /// phrase's long last syllable or a dip read better so, and the shift ran on: the SPPAS
    /// passages with their commas left out (`examples/timing_real.rs --no-punctuation`),
    /// phrase starts 250 / 1103 → 25 / 750 ms, ends 205 / 815 → 42 / 815 ms; the same in
    /// the telephone band with white or pink noise at 15 dB SNR 850 / 1415 → 40 / 1135 and
    /// 728 / 1275 → 40 / 1160 ms. With the commas, where noise makes gaps the text does not
    /// mark: white noise at 15 dB p90 25 → 11 ms, at 10 dB median 10 → 5 ms. 10 gave about
    /// the same as 4.
    pub within_word_pause_cost: f64,
    /// Shortest syllable, as a fraction of the mean syllable duration.
    pub min_duration_fraction: f64,
    /// Longest syllable, as a multiple of the mean syllable duration.
    pub max_duration_factor: f64,
    /// Fallback candidates are spaced at this fraction of the mean syllable duration.
    pub fallback_spacing_fraction: f64,
    /// A stretch between two neighbouring candidates at least this fraction of the mean
    /// syllable duration long gets a split candidate at its middle: a place for a boundary
    /// the audio hides there (a weak initial under noise), so that a phrase whose syllables
    /// outnumber its visible boundaries is not pushed across its pause into the next one.
    /// Set on the real development clips in noise (`examples/timing_real.rs`); 0.6–0.8 give
    /// the same figures, 1.0 loses part of the gain.
    pub split_min_fraction: f64,
    /// What a boundary at a split candidate costs (it has no evidence). 1–3 give the same
    /// development figures.
    pub split_cost: f64,
    /// A boundary may be placed this fraction of the syllable count away from where the mean
    /// rate puts it (the programme's band) …
    pub band_fraction: f64,
    /// … but at least this many syllables …
    pub band_min_syllables: f64,
    /// … and at most this many (which bounds the work on long passages).
    pub band_max_syllables: f64,
    /// The utterance reaches past its first and last strong frames (the edges that keep
    /// other talkers and a room's tail out) over a weak syllable's voiced nucleus at least
    /// this far over the noise floor, dB …
    pub weak_nucleus_over_floor_db: f64,
    /// … no more than this under the local speech level, dB …
    pub weak_nucleus_under_peak_db: f64,
    /// … and rising at least this much out of the dip between it and the speech kept, dB.
    pub weak_nucleus_rise_db: f64,
}

impl Default for SegmentationConfig {
    /// Chosen on the development set only (see `tests/data/speech/README.md`); accuracy is
    /// flat around each value (halving or doubling any weight moves the development p90 by at
    /// most a few ms). Why each:
    /// - 5 ms hops resolve boundaries well inside the 30 ms target; a 25 ms smoothing window
    ///   spans two or three pitch periods (shorter windows track the periods, longer blur
    ///   consonants).
    /// - A 1 kHz low band holds F0 and F1 of every vowel; 2.5 kHz and up is frication and the
    ///   upper formants.
    /// - The 10th percentile is silence in any clip with a little lead-in, closures or pauses;
    ///   the 95th is the vowels. An edge 4 dB over the floor keeps weak onsets (h, f, s) down to
    ///   a −40 dBFS noise floor; a core 8 dB over it (or 15 % of the range) rejects noise.
    /// - 25 ms bursts are clicks and 10 ms gaps flicker, both shorter than any syllable or
    ///   closure; 150 ms of silence is a pause (closures are 30–100 ms), unless an
    ///   obstruent follows where the text has no pause: up to 300 ms may be its closure and
    ///   the frication or aspiration that noise hides (together up to about 250 ms), where
    ///   the floor is within 25 dB of the speech (the weakest initials, h f and aspiration,
    ///   lie 20–30 dB under the vowels; a clean recording or a 1922 phonograph record, with
    ///   30 dB and more, shows them). These two were set from phonetic durations and
    ///   levels, then checked on the degraded clips of `tests/timing_robustness.rs`
    ///   (development and held-out together) and on `chao1922`.
    /// - Valleys of 2 dB between peaks within 20 dB of the median level catch sonorant onsets
    ///   (m, l, w) but not the aspiration after a closure.
    /// - A syllable before a pause 1.4 times its weight's share: Mandarin speakers lengthen a
    ///   phrase's last syllable by 30–60 % (and espeak-ng does too). Set from that and checked
    ///   on the degraded clips of `tests/timing_robustness.rs` and on `chao1922`: at 1.0 the
    ///   boundaries of reverberant and noisy clips drift toward the phrase's end (RT60 0.5 s
    ///   p90 98 ms, babble at 20 dB 41 ms; 78 and 28 ms at 1.4); 1.2 and 1.7 are close.
    /// - The weights: a gap inside a syllable (6) costs about as much as a syllable twice its
    ///   expected length (4 · ln²2 ≈ 1.9) three times over; a valley 0.4 per dB; a missed comma
    ///   pause (4) more than an unpunctuated one (2).
    /// - Syllables between 0.2 and 3.5 mean lengths; fallbacks every 0.75 mean lengths; a band
    ///   of ±25 % of the syllables, at least 12 and at most 40, around the mean-rate position
    ///   (a 1,000-syllable espeak-ng passage needs ±20; 40 leaves room for a human speaker's
    ///   drift in rate and bounds the work on long passages).
    /// - A sonorant-fall candidate where the high band falls 8 dB against the low band over
    ///   30 ms (a vowel's formant transitions move it less in that time; the fall into m n l
    ///   in `f2_P7` of `examples/timing_real.rs` is 11–15 dB) and the low band falls no more
    ///   than 3 dB (a vowel falling into a closure loses both bands; valleys already mark
    ///   those). Set on that clip; 6 and 11 dB give the same dev figures. Checked on the
    ///   espeak-ng sets, their degraded copies and `chao1922`: only three rows of the sweep
    ///   move, by a little (see the accuracy note).
    /// - A weak syllable past the utterance's strong edges: a voiced frame 30 dB over the
    ///   floor, within 18 dB of the speech level, rising 10 dB out of the dip before it. Set
    ///   on a real continuous clip (FlexAligner's `SP01_001`, see `examples/timing_real.rs`),
    ///   whose creaky last syllable lies 13 dB under the speech level and 45 dB over the
    ///   floor (its onsets 61 / 181 ms → 13 / 54 ms, median / p90), then checked on the
    ///   degraded clips of `tests/timing_robustness.rs`: 25 dB over the floor or no limit
    ///   under the speech level lets babble at 10 or 20 dB SNR in before the speech (p90
    ///   70 → 73 and 28 → 40 ms), 16 dB drops the level ramp's weak first syllables again.
    fn default() -> Self {
        SegmentationConfig {
            hop_s: 0.005,
            valley_window_s: 0.025,
            low_band_hz: 1000.0,
            high_band_hz: 2500.0,
            peak_percentile: 0.95,
            min_voicing_break_s: 0.02,
            voicing_merge_s: 0.04,
            voicing_break_penalty: 2.0,
            sonorant_fall_db: 8.0,
            sonorant_fall_s: 0.03,
            sonorant_low_drop_db: 3.0,
            background_db: 18.0,
            floor_window_s: 2.0,
            level_window_s: 2.0,
            floor_bias_db: 0.0,
            voicing_threshold: 0.6,
            min_voiced_s: 0.04,
            attach_s: 0.08,
            speech_margin_db: 8.0,
            speech_fraction: 0.15,
            edge_margin_db: 4.0,
            min_speech_s: 0.025,
            min_gap_s: 0.01,
            pause_min_s: 0.15,
            closure_max_s: 0.3,
            masking_range_db: 25.0,
            valley_min_db: 2.0,
            rise_fraction: 0.5,
            nucleus_margin_db: 20.0,
            duration_weight: 4.0,
            final_lengthening: 1.4,
            gap_penalty: 6.0,
            pause_penalty: 1000.0,
            valley_penalty_per_db: 0.4,
            missing_pause_cost: 4.0,
            unexpected_pause_cost: 2.0,
            within_word_pause_cost: 4.0,
            min_duration_fraction: 0.2,
            max_duration_factor: 3.5,
            fallback_spacing_fraction: 0.75,
            split_min_fraction: 0.8,
            split_cost: 2.0,
            band_fraction: 0.25,
            band_min_syllables: 12.0,
            band_max_syllables: 40.0,
            weak_nucleus_over_floor_db: 30.0,
            weak_nucleus_under_peak_db: 18.0,
            weak_nucleus_rise_db: 10.0,
        }
    }
}

impl SegmentationConfig {
    /// Checks every field is finite and in range; the error names the field.
    pub fn validate(&self) -> Result<(), TimingError> {
        let check = |field: &str, value: f64, ok: bool, rule: &str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(TimingError::Config {
                    field: format!("segmentation.{field}"),
                    message: format!("{value} {rule}"),
                })
            }
        };
        check(
            "hop_s",
            self.hop_s,
            (0.001..=0.05).contains(&self.hop_s),
            "must be in 0.001–0.05 s",
        )?;
        let positive = [
            ("valley_window_s", self.valley_window_s),
            ("low_band_hz", self.low_band_hz),
            ("high_band_hz", self.high_band_hz),
            ("duration_weight", self.duration_weight),
            ("final_lengthening", self.final_lengthening),
            ("min_duration_fraction", self.min_duration_fraction),
            ("max_duration_factor", self.max_duration_factor),
            ("fallback_spacing_fraction", self.fallback_spacing_fraction),
            ("split_min_fraction", self.split_min_fraction),
            ("band_fraction", self.band_fraction),
            ("band_min_syllables", self.band_min_syllables),
            ("band_max_syllables", self.band_max_syllables),
            ("floor_window_s", self.floor_window_s),
            ("sonorant_fall_s", self.sonorant_fall_s),
            ("level_window_s", self.level_window_s),
        ];
        for (field, value) in positive {
            check(field, value, value > 0.0, "must be > 0")?;
        }
        let non_negative = [
            ("speech_margin_db", self.speech_margin_db),
            ("edge_margin_db", self.edge_margin_db),
            ("min_speech_s", self.min_speech_s),
            ("min_gap_s", self.min_gap_s),
            ("pause_min_s", self.pause_min_s),
            ("closure_max_s", self.closure_max_s),
            ("masking_range_db", self.masking_range_db),
            ("valley_min_db", self.valley_min_db),
            ("nucleus_margin_db", self.nucleus_margin_db),
            ("gap_penalty", self.gap_penalty),
            ("pause_penalty", self.pause_penalty),
            ("valley_penalty_per_db", self.valley_penalty_per_db),
            ("missing_pause_cost", self.missing_pause_cost),
            ("unexpected_pause_cost", self.unexpected_pause_cost),
            ("within_word_pause_cost", self.within_word_pause_cost),
            ("split_cost", self.split_cost),
            ("min_voiced_s", self.min_voiced_s),
            ("attach_s", self.attach_s),
            ("floor_bias_db", self.floor_bias_db),
            ("min_voicing_break_s", self.min_voicing_break_s),
            ("voicing_merge_s", self.voicing_merge_s),
            ("voicing_break_penalty", self.voicing_break_penalty),
            ("sonorant_fall_db", self.sonorant_fall_db),
            ("sonorant_low_drop_db", self.sonorant_low_drop_db),
            ("background_db", self.background_db),
            (
                "weak_nucleus_over_floor_db",
                self.weak_nucleus_over_floor_db,
            ),
            (
                "weak_nucleus_under_peak_db",
                self.weak_nucleus_under_peak_db,
            ),
            ("weak_nucleus_rise_db", self.weak_nucleus_rise_db),
        ];
        for (field, value) in non_negative {
            check(field, value, value >= 0.0, "must be ≥ 0")?;
        }
        for (field, value) in [
            ("peak_percentile", self.peak_percentile),
            ("speech_fraction", self.speech_fraction),
            ("rise_fraction", self.rise_fraction),
            ("voicing_threshold", self.voicing_threshold),
        ] {
            check(field, value, (0.0..=1.0).contains(&value), "must be in 0–1")?;
        }
        check(
            "max_duration_factor",
            self.max_duration_factor,
            self.max_duration_factor > 1.0 && self.min_duration_fraction < 1.0,
            "must be > 1 (and min_duration_fraction < 1)",
        )
    }
}

/// The result of segmenting one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// `(start_s, end_s)` per syllable.
    pub spans: Vec<(f64, f64)>,
    /// Silent spans: leading and trailing silence, and the gaps chosen as pauses.
    pub pauses: Vec<(f64, f64)>,
    /// Indices (0-based) of the syllables after which the text asked for a pause but no
    /// silent gap was found.
    pub missing_pauses: Vec<usize>,
    /// Confidence (0–1) of each syllable's span: the strength of the evidence for its two
    /// boundaries, whether it holds a voiced nucleus, and how far its length is from the
    /// expected one.
    pub confidence: Vec<f64>,
    /// Where the audio and the text disagree: `(syllable index, message)`, in time order;
    /// each message names the time.
    pub findings: Vec<(usize, String)>,
}

/// What the segmenter needs to know of the text, per syllable.
#[derive(Debug, Clone, PartialEq)]
pub struct SyllablePlan {
    /// Relative expected duration (1 for a full tone).
    pub weight: f64,
    /// The syllable ends in a nasal (-n, -ng): its end is where the valley after it rises,
    /// not where it falls.
    pub nasal_coda: bool,
    /// The syllable starts with a sonorant, a glide or its vowel (m n l r, y w, zero initial):
    /// after a nasal coda there is no fall in energy where it begins.
    pub sonorant_onset: bool,
    /// The syllable starts with a nasal or a liquid (m n l r): after a nasal coda the two
    /// share one valley of the energy, and the boundary lies inside it.
    pub sonorant_consonant_onset: bool,
    /// The syllable starts with an obstruent (a stop, affricate or fricative: b p d t g k z c
    /// s zh ch sh j q x f h): a silent stretch before it may be its closure, or its frication
    /// hidden under noise.
    pub obstruent_onset: bool,
    /// The text has punctuation after this syllable.
    pub pause_after: bool,
    /// The next syllable continues this one's word (the text front end's segmentation): a
    /// speaker does not pause there, and a pause placed there costs
    /// [`SegmentationConfig::within_word_pause_cost`] more.
    pub within_word: bool,
}

/// What a boundary's placement needs to know of the syllable after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct NextOnset {
    /// It starts with a sonorant, a glide or its vowel ([`SyllablePlan::sonorant_onset`]).
    sonorant: bool,
    /// It starts with an obstruent ([`SyllablePlan::obstruent_onset`]).
    obstruent: bool,
    /// It starts with a nasal or a liquid ([`SyllablePlan::sonorant_consonant_onset`]).
    consonant: bool,
}

/// How boundary `j` (after syllable `j`) uses candidate `c`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Placement {
    /// Syllable `j` ends here.
    end_s: f64,
    /// Syllable `j + 1` starts here.
    next_start_s: f64,
    /// The boundary is a pause.
    pause: bool,
    /// Cost of the boundary itself.
    cost: f64,
}

/// A gap read as a closure (the next syllable starts where it starts) is a pause-length one:
/// only an obstruent's closure, or its frication hidden under noise, explains it, and only
/// where the text has no pause.
fn placement(
    c: &Candidate,
    p: &SyllablePlan,
    next: NextOnset,
    config: &SegmentationConfig,
) -> Placement {
    let end_s = match (p.nasal_coda && next.sonorant, next.consonant) {
        (true, true) => c.shared_end_s,
        (true, false) => c.coda_end_s,
        (false, _) => c.end_s,
    };
    let long_gap = c.gap_end_s - c.end_s >= config.pause_min_s;
    let (pause, cost) = match (c.evidence, p.pause_after) {
        (Evidence::Gap { as_pause: true }, true) => {
            // A gap shorter than a pause is only partly one.
            let short = 1.0 - (c.gap_end_s - c.end_s) / config.pause_min_s.max(f64::MIN_POSITIVE);
            (true, config.missing_pause_cost * short.max(0.0))
        }
        (Evidence::Gap { as_pause: true }, false) => (true, config.unexpected_pause_cost),
        (Evidence::Gap { as_pause: false }, pause_after)
            if long_gap && (pause_after || !next.obstruent) =>
        {
            (false, f64::INFINITY)
        }
        (_, true) => (false, config.missing_pause_cost),
        (_, false) => (false, 0.0),
    };
    let cost = if c.evidence == Evidence::Split {
        cost + config.split_cost
    } else {
        cost
    };
    Placement {
        end_s,
        next_start_s: if pause { c.gap_end_s } else { end_s },
        pause,
        cost,
    }
}

/// Segments `audio` into `plan.len()` syllables. `None` when the audio holds no speech or
/// `plan` is empty.
pub fn segment(
    audio: &Audio,
    plan: &[SyllablePlan],
    config: &SegmentationConfig,
) -> Option<Segmentation> {
    let n = plan.len();
    if n == 0 || audio.sample_rate_hz == 0 {
        return None;
    }
    let features = analyze(audio, config);
    let map = speech_map(&features, config)?;
    let hop = features.hop_s;
    let start_s = map.start as f64 * hop;
    let end_s = (map.end as f64 * hop).min(audio.duration_s());
    let long_gaps_s: f64 = map
        .gaps
        .iter()
        .map(|&(gs, ge)| (ge - gs) as f64 * hop)
        .filter(|&g| g >= config.pause_min_s)
        .sum();
    let speech_s = (end_s - start_s - long_gaps_s).max(hop * n as f64);
    let mean_s = speech_s / n as f64;
    let cands = candidates(&features, &map, mean_s, config);

    // Each syllable's share of the speech: its weight, lengthened before a pause.
    let weights: Vec<f64> = plan
        .iter()
        .enumerate()
        .map(|(j, p)| {
            if p.pause_after || j + 1 == n {
                p.weight * config.final_lengthening
            } else {
                p.weight
            }
        })
        .collect();
    let total_weight: f64 = weights.iter().sum();
    let expected_s: Vec<f64> = weights
        .iter()
        .map(|w| (speech_s * w / total_weight.max(f64::MIN_POSITIVE)).max(hop))
        .collect();
    let expected_ln: Vec<f64> = expected_s.iter().map(|e| e.ln()).collect();
    let problem = Problem {
        cands: &cands,
        plan,
        expected_ln: &expected_ln,
        start_s,
        end_s,
        mean_s,
        config,
    };
    // The boundary placements and the strength of their evidence: from the programme, or
    // (when it has no solution, as when the text has far more syllables than the speech can
    // hold) a proportional split.
    let from_programme = problem.solve().and_then(|chosen| {
        chosen
            .iter()
            .zip(plan)
            .take(n - 1)
            .enumerate()
            .map(|(j, (c, p))| {
                let c = cands.get((*c)?)?;
                let next = plan.get(j + 1).map_or(NextOnset::default(), |q| NextOnset {
                    sonorant: q.sonorant_onset,
                    obstruent: q.obstruent_onset,
                    consonant: q.sonorant_consonant_onset,
                });
                Some((placement(c, p, next, config), c.strength))
            })
            .collect::<Option<Vec<(Placement, f64)>>>()
    });
    let fitted = from_programme.is_some();
    let (placements, strengths): (Vec<Placement>, Vec<f64>) = from_programme
        .unwrap_or_else(|| {
            proportional(plan, start_s, end_s, config)
                .into_iter()
                .map(|p| (p, assess::NO_EVIDENCE))
                .collect()
        })
        .into_iter()
        .unzip();
    let mut seg = spans_and_pauses(plan, &placements, start_s, end_s, audio.duration_s());
    let assessment = assess::Assessment {
        features: &features,
        map: &map,
        strengths: &strengths,
        expected_s: &expected_s,
        fitted,
        config,
    };
    seg.confidence = assessment.confidence(&seg.spans);
    seg.findings = assessment.findings(&seg.spans);
    Some(seg)
}

/// Turns boundary placements into syllable spans and pauses (leading and trailing silence
/// included).
fn spans_and_pauses(
    plan: &[SyllablePlan],
    placements: &[Placement],
    start_s: f64,
    end_s: f64,
    duration_s: f64,
) -> Segmentation {
    let n = plan.len();
    let mut spans = Vec::with_capacity(n);
    let mut pauses = Vec::new();
    let mut missing_pauses = Vec::new();
    if start_s > 0.0 {
        pauses.push((0.0, start_s));
    }
    let mut t = start_s;
    for (j, p) in plan.iter().enumerate() {
        let Some(place) = placements.get(j).filter(|_| j + 1 < n) else {
            spans.push((t, end_s.max(t)));
            continue;
        };
        let end = place.end_s.max(t);
        spans.push((t, end));
        if place.pause && place.next_start_s > end {
            pauses.push((end, place.next_start_s));
        }
        if p.pause_after && !place.pause {
            missing_pauses.push(j);
        }
        t = place.next_start_s.max(end);
    }
    if duration_s > end_s {
        pauses.push((end_s, duration_s));
    }
    Segmentation {
        spans,
        pauses,
        missing_pauses,
        confidence: Vec::new(),
        findings: Vec::new(),
    }
}

/// When the programme has no solution: boundaries at a split of the speech in proportion
/// to the syllables' weights, none of them a pause.
fn proportional(
    plan: &[SyllablePlan],
    start_s: f64,
    end_s: f64,
    config: &SegmentationConfig,
) -> Vec<Placement> {
    let total: f64 = plan.iter().map(|p| p.weight).sum();
    let mut acc = 0.0;
    plan.iter()
        .take(plan.len().saturating_sub(1))
        .map(|p| {
            acc += p.weight;
            let t = start_s + (end_s - start_s) * acc / total.max(f64::MIN_POSITIVE);
            Placement {
                end_s: t,
                next_start_s: t,
                pause: false,
                cost: if p.pause_after {
                    config.missing_pause_cost
                } else {
                    0.0
                },
            }
        })
        .collect()
}

/// Times the syllables from the audio alone; also each syllable's confidence.
pub(crate) fn timeline(
    transcript: &Transcript,
    syllables: &[&Syllable],
    audio: SourceAudio<'_>,
    config: &TimingConfig,
) -> Result<(Timeline, Vec<f64>), TimingError> {
    let source_name = audio.source_name;
    let a = audio.audio;
    let audio_error = |message: String| TimingError::Audio {
        source_name: source_name.to_string(),
        message,
    };
    if a.sample_rate_hz == 0 {
        return Err(audio_error("the sample rate is 0 Hz".to_string()));
    }
    if a.samples.is_empty() {
        return Err(audio_error("the audio holds no samples".to_string()));
    }
    if let Some(k) = first_non_finite(&a.samples) {
        return Err(audio_error(format!("sample {k} is not a finite number")));
    }
    let (_, after) = super::pauses_after_syllables(transcript);
    let last = syllables.len().saturating_sub(1);
    let within_word = crate::text::polyphone::word_continues(syllables);
    let plan: Vec<SyllablePlan> = syllables
        .iter()
        .enumerate()
        .map(|(i, s)| SyllablePlan {
            weight: syllable_weight(s, config),
            nasal_coda: {
                let toneless = s.pinyin.trim_end_matches(|c: char| c.is_ascii_digit());
                toneless.ends_with('n') || toneless.ends_with("ng")
            },
            sonorant_onset: matches!(s.initial.as_str(), "" | "m" | "n" | "l" | "r")
                || s.pinyin.starts_with(['y', 'w']),
            sonorant_consonant_onset: matches!(s.initial.as_str(), "m" | "n" | "l" | "r"),
            obstruent_onset: !matches!(s.initial.as_str(), "" | "m" | "n" | "l" | "r")
                && !s.pinyin.starts_with(['y', 'w']),
            pause_after: i < last && after.get(i).is_some_and(Option::is_some),
            within_word: i < last && within_word.get(i) == Some(&true),
        })
        .collect();
    let Some(seg) = segment(a, &plan, &config.segmentation) else {
        let peak = a.samples.iter().fold(0.0f32, |m, s| m.max(s.abs()));
        let peak_db = 20.0 * f64::from(peak).max(1e-10).log10();
        return Err(audio_error(if peak_db < -90.0 {
            format!("no speech found: the audio is silent (peak {peak_db:.0} dBFS)")
        } else {
            format!(
                "no speech found: the audio (peak {peak_db:.0} dBFS) holds no voiced sound \
                 above its noise floor: noise, hum, breaths or clicks only"
            )
        }));
    };
    let mut pauses = Vec::new();
    for &(s, e) in &seg.pauses {
        push_pause(&mut pauses, s, e);
    }
    let position_of = |j: usize| syllables.get(j).map_or(0, |s| s.position);
    let findings = seg.findings.iter().map(|(j, message)| Diagnostic {
        position: position_of(*j),
        message: format!("{source_name}: {message}"),
    });
    let diagnostics = seg
        .missing_pauses
        .iter()
        .filter_map(|&j| {
            let (kind, position) = after.get(j).copied().flatten()?;
            let mark = match kind {
                PauseKind::Short => "comma",
                PauseKind::Long => "sentence end",
            };
            Some(Diagnostic {
                position,
                message: format!(
                    "{source_name}: no pause found in the audio at the {mark} (character \
                     {position}); the syllables around it are cut at the likeliest boundary \
                     instead"
                ),
            })
        })
        .chain(findings)
        .collect();
    Ok((
        Timeline {
            spans: seg.spans,
            pauses,
            duration_s: a.duration_s(),
            diagnostics,
        },
        seg.confidence,
    ))
}

/// The index of the first sample that is NaN or infinite. A block of samples is tested
/// whole, without stopping at the first bad one, so that the test is a few vector
/// instructions per block rather than a branch per sample (a search that stops early cost
/// as much as a twentieth of the timing of clean audio); only a block that holds one is
/// searched.
fn first_non_finite(samples: &[f32]) -> Option<usize> {
    const BLOCK: usize = 256;
    samples
        .chunks(BLOCK)
        .enumerate()
        .find(|(_, block)| block.iter().fold(false, |bad, s| bad | !s.is_finite()))
        .and_then(|(b, block)| {
            let k = block.iter().position(|s| !s.is_finite())?;
            Some(b * BLOCK + k)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(pause_after: bool) -> SyllablePlan {
        SyllablePlan {
            within_word: false,
            weight: 1.0,
            nasal_coda: false,
            sonorant_onset: false,
            sonorant_consonant_onset: false,
            obstruent_onset: false,
            pause_after,
        }
    }

    #[test]
    fn the_first_non_finite_sample_is_found_in_any_block() {
        let mut samples = vec![0.5f32; 1000];
        assert_eq!(first_non_finite(&samples), None);
        assert_eq!(first_non_finite(&[]), None);
        samples[700] = f32::INFINITY;
        samples[900] = f32::NAN;
        assert_eq!(first_non_finite(&samples), Some(700));
        samples[3] = f32::NAN;
        assert_eq!(first_non_finite(&samples), Some(3));
    }

    #[test]
    fn a_pause_length_gap_is_a_closure_only_before_an_obstruent_where_the_text_has_no_pause() {
        let config = SegmentationConfig::default();
        // A 200 ms gap, read as a closure: the next syllable starts where it starts.
        let gap = Candidate {
            at_s: 1.1,
            end_s: 1.0,
            coda_end_s: 1.0,
            shared_end_s: 1.0,
            gap_end_s: 1.2,
            swallow_penalty: config.pause_penalty,
            strength: 1.0,
            evidence: Evidence::Gap { as_pause: false },
        };
        let obstruent = NextOnset {
            sonorant: false,
            obstruent: true,
            consonant: false,
        };
        let sonorant = NextOnset {
            sonorant: true,
            obstruent: false,
            consonant: true,
        };
        let closure = placement(&gap, &plan(false), obstruent, &config);
        assert_eq!((closure.next_start_s, closure.pause), (1.0, false));
        assert_eq!(closure.cost, 0.0);
        assert!(
            placement(&gap, &plan(false), sonorant, &config)
                .cost
                .is_infinite()
        );
        assert!(
            placement(&gap, &plan(true), obstruent, &config)
                .cost
                .is_infinite()
        );
        // A short gap (a stop closure) may be read so before anything.
        let short = Candidate {
            gap_end_s: 1.05,
            ..gap
        };
        assert!(
            placement(&short, &plan(false), sonorant, &config)
                .cost
                .is_finite()
        );
    }

    /// A comma read at a gap costs the part of the missing-pause cost by which the gap falls
    /// short of a pause: under noise every dip to the floor is a gap, and a free comma at a
    /// short one moved whole phrases across the real pause (SPPAS passages in noise).
    #[test]
    fn a_comma_at_a_gap_shorter_than_a_pause_costs_the_part_it_falls_short() {
        let config = SegmentationConfig::default();
        let gap = |length_s: f64| Candidate {
            at_s: 1.0 + length_s / 2.0,
            end_s: 1.0,
            coda_end_s: 1.0,
            shared_end_s: 1.0,
            gap_end_s: 1.0 + length_s,
            swallow_penalty: config.gap_penalty,
            strength: 1.0,
            evidence: Evidence::Gap { as_pause: true },
        };
        let next = NextOnset::default();
        let cost = |length_s: f64| placement(&gap(length_s), &plan(true), next, &config).cost;
        let short = 0.2 * config.pause_min_s;
        assert!((cost(short) - 0.8 * config.missing_pause_cost).abs() < 1e-9);
        assert!(cost(0.5 * config.pause_min_s) < cost(short));
        assert!(cost(config.pause_min_s).abs() < 1e-9);
        assert_eq!(cost(1.0), 0.0);
        // A comma with no gap at all still costs the whole of it.
        let valley = Candidate {
            evidence: Evidence::Valley,
            gap_end_s: 1.0,
            ..gap(0.0)
        };
        assert_eq!(
            placement(&valley, &plan(true), next, &config).cost,
            config.missing_pause_cost
        );
        // Without punctuation a gap read as a pause costs the unexpected-pause cost.
        assert_eq!(
            placement(&gap(short), &plan(false), next, &config).cost,
            config.unexpected_pause_cost
        );
    }

    /// Three voiced syllables at 16 kHz (a 125 Hz voice, ten harmonics), the last 15 dB
    /// weaker, 60 ms apart, in 0.5 s of lead-in and tail; plus white noise 27 dB under the
    /// loud syllables whose level is scaled over time by `noise_gain` (deterministic).
    /// Returns the audio and the weak syllable's `(start, end)`.
    fn weak_last_syllable_in_noise(noise_gain: impl Fn(f64) -> f64) -> (Audio, (f64, f64)) {
        syllables_in_noise(-15.0, 10, -27.0, noise_gain)
    }

    /// Two syllables and a weaker last one (`weak_db` under them), 125 Hz voices of
    /// `harmonics` harmonics falling as 1/h, in white noise `noise_db` under the loud ones
    /// (times `noise_gain(t)`), 0.5 s of noise around: the audio and the weak syllable's span.
    fn syllables_in_noise(
        weak_db: f64,
        harmonics: usize,
        noise_db: f64,
        noise_gain: impl Fn(f64) -> f64,
    ) -> (Audio, (f64, f64)) {
        let weak = (1.02, 1.22);
        let voices = Voices {
            syllables: &[
                (0.5, 0.7, 0.0),
                (0.76, 0.96, 0.0),
                (weak.0, weak.1, weak_db),
            ],
            breaths: &[],
            harmonics,
            noise_db,
            duration_s: 1.72,
        };
        (voices.render(noise_gain), weak)
    }

    /// Synthetic speech at 16 kHz (deterministic): voiced syllables `(start, end, dB)` — a
    /// 125 Hz voice of `harmonics` harmonics falling as 1/h, dB against the loud ones, with
    /// 10 ms ramps — and unvoiced bursts (a breath: white noise, same convention), over white
    /// noise `noise_db` under the loud syllables, for `duration_s`.
    struct Voices<'a> {
        syllables: &'a [(f64, f64, f64)],
        breaths: &'a [(f64, f64, f64)],
        harmonics: usize,
        noise_db: f64,
        duration_s: f64,
    }

    impl Voices<'_> {
        /// The audio, the noise's level scaled over time by `noise_gain`.
        fn render(&self, noise_gain: impl Fn(f64) -> f64) -> Audio {
            let rate = 16_000.0;
            let mut noise = features::TestNoise::default();
            let voice_rms = 0.1;
            let gain = |db: f64| 10f64.powf(db / 20.0);
            let noise_rms = voice_rms * gain(self.noise_db);
            let ramp = |t: f64, a: f64, b: f64| ((t - a).min(b - t) / 0.01).clamp(0.0, 1.0);
            let within = |t: f64| move |s: &&(f64, f64, f64)| t >= s.0 && t < s.1;
            let samples = (0..(self.duration_s * rate) as usize)
                .map(|k| {
                    let t = k as f64 / rate;
                    let w = 2.0 * std::f64::consts::PI * 125.0 * t;
                    let mut v = noise_gain(t) * noise_rms * noise.normal();
                    for &(a, b, db) in self.syllables.iter().filter(within(t)) {
                        let voice: f64 = (1..=self.harmonics)
                            .map(|h| (h as f64 * w).sin() / h as f64)
                            .sum();
                        v += ramp(t, a, b) * gain(db) * voice_rms * voice / 0.9;
                    }
                    for &(a, b, db) in self.breaths.iter().filter(within(t)) {
                        v += ramp(t, a, b) * gain(db) * voice_rms * noise.normal();
                    }
                    v as f32
                })
                .collect();
            Audio {
                sample_rate_hz: 16_000,
                samples,
            }
        }
    }

    /// A weak last vowel that white noise hides from the whole band but not from the low band
    /// ([`Features::level_db`]) is in the utterance, and the last syllable is placed on it.
    #[test]
    fn a_weak_vowel_that_white_noise_hides_from_the_whole_band_stays_in_the_utterance() {
        // The last syllable 15 dB under the others, all of it under 1 kHz; white noise 18 dB
        // under the loud ones: the weak one stands 4 dB over the whole signal's floor (less
        // than a weak nucleus needs; the speech map ended before it) and 11 dB over the low
        // band's noise.
        let config = SegmentationConfig::default();
        let (audio, weak) = syllables_in_noise(-15.0, 6, -18.0, |_| 1.0);
        let features = analyze(&audio, &config);
        assert!(features.steady_noise);
        let k = (0.5 * (weak.0 + weak.1) / features.hop_s) as usize;
        assert!(features.level_db[k] - features.floor_db[k] > 8.0);
        let seg = segment(&audio, &vec![plan(false); 3], &config).unwrap();
        let last = seg.spans[2];
        assert!(
            (last.1 - weak.1).abs() < 0.03 && last.0 > weak.0 - 0.07 && last.0 < weak.0 + 0.03,
            "the weak syllable at {weak:?}, the last span {last:?}"
        );
    }

    /// A weak last syllable in steady noise (15 dB under the utterance's loud syllables, 12 dB
    /// over the noise: nothing in it is 30 dB over the floor) is the speaker's: the steady
    /// noise holds no other talker, so the rules that keep babble out of the utterance's ends
    /// do not cut it (real read speech in noise lost its weak, creaky last syllables so).
    #[test]
    fn a_weak_last_syllable_in_steady_noise_stays_in_the_utterance() {
        let config = SegmentationConfig::default();
        let (audio, weak) = weak_last_syllable_in_noise(|_| 1.0);
        let features = analyze(&audio, &config);
        assert!(features.steady_noise);
        let seg = segment(&audio, &vec![plan(false); 3], &config).unwrap();
        // It ends where the weak syllable ends, and starts at the silence before it (the
        // closure goes with the syllable after it) or at the syllable itself.
        let last = seg.spans[2];
        assert!(
            (last.1 - weak.1).abs() < 0.03 && last.0 > weak.0 - 0.07 && last.0 < weak.0 + 0.03,
            "the weak syllable at {weak:?}, the last span {last:?}"
        );
        // Noise whose level swings at a syllabic rate with brief deep dips (as a mixture of
        // voices does) is not steady.
        let (fluctuating, _) = weak_last_syllable_in_noise(|t| {
            0.15 + (2.0 * std::f64::consts::PI * 3.0 * t).sin().abs()
        });
        assert!(!analyze(&fluctuating, &config).steady_noise);
    }

    /// A phrase with one boundary fewer in the audio than its text needs (two syllables in
    /// one long vowel, as when a weak initial sinks under noise) keeps its syllables before
    /// its comma: a split candidate in the long vowel takes the missing boundary, where
    /// before the phrase's last syllable was pushed across the pause into the next phrase
    /// (SPPAS `f2_P7` in noise, `examples/timing_real.rs`).
    #[test]
    fn a_phrase_one_boundary_short_keeps_its_syllables_before_its_pause() {
        let syllables = [
            (0.5, 0.7, 0.0),
            (0.76, 1.06, 0.0),
            (1.56, 1.76, 0.0),
            (1.82, 2.02, 0.0),
        ];
        let audio = quiet_recording(&syllables, &[], -50.0, 2.5);
        let mut text = vec![plan(false); 5];
        text[2].pause_after = true;
        let run = |config: &SegmentationConfig| segment(&audio, &text, config).unwrap();
        let seg = run(&SegmentationConfig::default());
        assert!(seg.missing_pauses.is_empty(), "{seg:?}");
        let (end, start) = (seg.spans[2].1, seg.spans[3].0);
        assert!(
            (end - 1.06).abs() < 0.03 && (start - 1.56).abs() < 0.03,
            "the comma's pause is 1.06–1.56 s, the programme put it at {end:.3}–{start:.3} s"
        );
        // The long vowel is shared, not given to one syllable.
        let (a, b) = (seg.spans[1], seg.spans[2]);
        assert!(a.1 - a.0 > 0.08 && b.1 - b.0 > 0.08, "{a:?} {b:?}");
        // Without splits the same audio shifts the phrase (the failure this guards).
        let without = SegmentationConfig {
            split_min_fraction: 100.0,
            ..SegmentationConfig::default()
        };
        let shifted = run(&without);
        assert!(
            (shifted.spans[3].0 - 1.56).abs() > 0.1 || !shifted.missing_pauses.is_empty(),
            "{shifted:?}"
        );
    }

    /// A quiet recording: [`Voices`] of ten harmonics over a steady noise floor `floor_db`
    /// under the loud syllables.
    fn quiet_recording(
        syllables: &[(f64, f64, f64)],
        breaths: &[(f64, f64, f64)],
        floor_db: f64,
        duration_s: f64,
    ) -> Audio {
        let voices = Voices {
            syllables,
            breaths,
            harmonics: 10,
            noise_db: floor_db,
            duration_s,
        };
        voices.render(|_| 1.0)
    }

    /// The speech map's gaps, in seconds.
    fn gaps_s(features: &Features, config: &SegmentationConfig) -> Vec<(f64, f64)> {
        let map = speech_map(features, config).unwrap();
        let s = |k: usize| k as f64 * features.hop_s;
        map.gaps.iter().map(|&(a, b)| (s(a), s(b))).collect()
    }

    /// Asserts that `gaps` are `expected`, each end within `tolerance_s`.
    fn assert_gaps(gaps: &[(f64, f64)], expected: &[(f64, f64)], tolerance_s: f64) {
        assert_eq!(gaps.len(), expected.len(), "{gaps:?}");
        for (gap, (from, to)) in gaps.iter().zip(expected) {
            assert!(
                (gap.0 - from).abs() < tolerance_s && (gap.1 - to).abs() < tolerance_s,
                "{gaps:?}"
            );
        }
    }

    /// A weak syllable between two stop closures (22 dB under the loud ones, more than the
    /// strong test allows) stays in the speech map: left out, the two closures read as one
    /// gap of pause length, and a comma's pause moved there from where the speaker paused.
    #[test]
    fn a_weak_syllable_between_two_closures_keeps_the_closures_apart() {
        let config = SegmentationConfig::default();
        let audio = quiet_recording(
            &[(0.5, 0.75, 0.0), (0.86, 0.98, -22.0), (1.045, 1.3, 0.0)],
            &[],
            -75.0,
            1.8,
        );
        let gaps = gaps_s(&analyze(&audio, &config), &config);
        assert_gaps(&gaps, &[(0.75, 0.86), (0.98, 1.045)], 0.02);
    }

    /// A breath right after a phrase's last vowel, well over the floor of a quiet recording,
    /// is not part of the phrase: the gap after the phrase starts where the vowel ends.
    #[test]
    fn a_breath_after_a_phrase_in_a_quiet_recording_is_not_speech() {
        let config = SegmentationConfig::default();
        let audio = quiet_recording(
            &[
                (0.5, 0.75, 0.0),
                (0.8, 1.0, 0.0),
                (1.7, 1.95, 0.0),
                (2.0, 2.2, 0.0),
            ],
            &[(1.01, 1.45, -45.0)],
            -80.0,
            2.7,
        );
        let gaps = gaps_s(&analyze(&audio, &config), &config);
        let pause = gaps.iter().find(|g| g.1 - g.0 > 0.3);
        assert!(
            pause.is_some_and(|g| (g.0 - 1.0).abs() < 0.02 && (g.1 - 1.7).abs() < 0.02),
            "{gaps:?}"
        );
    }

    /// Under steady noise, a weak voiced syllable between two closures that stands only 7 dB
    /// over the floor (and 24 dB under the speech level) stays in the speech map and keeps
    /// the closures apart; where the noise is not steady (babble) it must stand as far over
    /// the floor as a weak nucleus. Features made by hand: what the speech map reads of a
    /// telephone-band sentence in noise, whose weak `yi` and `li` had vanished and two pauses
    /// had taken their place.
    #[test]
    fn in_steady_noise_a_weak_syllable_between_two_closures_keeps_them_apart() {
        let config = SegmentationConfig::default();
        let hop_s = 0.005;
        let n = (1.8 / hop_s) as usize;
        let syllables = [(0.5, 0.75, -15.0), (0.86, 0.98, -39.0), (1.045, 1.3, -15.0)];
        let at = |k: usize| {
            let t = k as f64 * hop_s;
            syllables.iter().find(|s| t >= s.0 && t < s.1).map(|s| s.2)
        };
        let features = |steady_noise: bool| Features {
            hop_s,
            level_db: (0..n).map(|k| at(k).unwrap_or(-46.0)).collect(),
            low_db: vec![-60.0; n],
            high_db: vec![-60.0; n],
            voicing: (0..n)
                .map(|k| if at(k).is_some() { 0.95 } else { 0.0 })
                .collect(),
            floor_db: vec![-46.0; n],
            high_snr_db: vec![0.0; n],
            peak_db: vec![-15.0; n],
            steady_noise,
        };
        let steady = gaps_s(&features(true), &config);
        assert_gaps(&steady, &[(0.75, 0.86), (0.98, 1.045)], 0.01);
        let fluctuating = gaps_s(&features(false), &config);
        assert_eq!(fluctuating.len(), 1, "{fluctuating:?}");
    }
}
