#![no_main]
//! `lipcore::library::VisemeLibrary::load` with one viseme CSV replaced by the input: the
//! first byte picks which of the 14 files, the rest is its contents. The other 13 are the
//! project's own (`visemes/`), so the input reaches every check of a full library.
use libfuzzer_sys::fuzz_target;

const FILES: [(&str, &[u8]); 14] = [
    ("V1_BPM.csv", include_bytes!("../../visemes/V1_BPM.csv")),
    ("V2_F.csv", include_bytes!("../../visemes/V2_F.csv")),
    ("V3_D.csv", include_bytes!("../../visemes/V3_D.csv")),
    ("V4_GKH.csv", include_bytes!("../../visemes/V4_GKH.csv")),
    ("V5_JQX.csv", include_bytes!("../../visemes/V5_JQX.csv")),
    ("V6_ZCS.csv", include_bytes!("../../visemes/V6_ZCS.csv")),
    ("V7_ZH.csv", include_bytes!("../../visemes/V7_ZH.csv")),
    ("V8_A.csv", include_bytes!("../../visemes/V8_A.csv")),
    ("V9_O.csv", include_bytes!("../../visemes/V9_O.csv")),
    ("V10_E.csv", include_bytes!("../../visemes/V10_E.csv")),
    ("V11_I.csv", include_bytes!("../../visemes/V11_I.csv")),
    ("V12_U.csv", include_bytes!("../../visemes/V12_U.csv")),
    ("V13_V.csv", include_bytes!("../../visemes/V13_V.csv")),
    ("V14_AI.csv", include_bytes!("../../visemes/V14_AI.csv")),
];

fuzz_target!(|data: &[u8]| {
    let Some((&pick, contents)) = data.split_first() else {
        return;
    };
    let replaced = usize::from(pick) % FILES.len();
    let mut files = FILES;
    if let Some(file) = files.get_mut(replaced) {
        file.1 = contents;
    }
    let options = lipcore::library::LibraryOptions::default();
    if let Ok(library) = lipcore::library::VisemeLibrary::load("fuzz", &files, &options) {
        for viseme in library.visemes() {
            let _ = viseme.sample(0.5);
            let _ = viseme.peak();
        }
    }
});
