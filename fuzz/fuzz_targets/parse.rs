//! Arbitrary bytes as a problem file: an input error or a problem, never a panic; a problem
//! that loads analyses to finite figures.

#![no_main]

mod checks;

use libfuzzer_sys::fuzz_target;
use tolalloc::{Error, Problem};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match Problem::from_toml_str(&text, "fuzz.toml") {
        Ok(p) => {
            if checks::small(&p) {
                checks::analyse(&p);
            }
        }
        Err(Error::Input(e)) => {
            let shown = e.to_string();
            assert!(shown.starts_with("fuzz.toml"), "{shown}");
            assert!(
                e.key.is_none() || e.line().is_some(),
                "a key but no line: {shown}"
            );
        }
        Err(e) => panic!("not an input error: {e}"),
    }
});
