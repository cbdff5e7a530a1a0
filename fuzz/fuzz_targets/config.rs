//! Fuzzes the parameter parsers: the input as a TOML config file, each of
//! its lines as a `--set key=value`, and each line as a `--samples` value.
//! Every outcome must be a value or an error, never a panic.
#![no_main]

use cellagg::model::params::Params;
use cellagg::observe::schedule::SampleSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(p) = Params::from_sources(Some(("fuzz.toml", text)), &[]) {
        p.validate().expect("from_sources returns valid parameters");
    }
    let sets: Vec<String> = text.lines().map(str::to_string).collect();
    if let Ok(p) = Params::from_sources(None, &sets) {
        p.validate().expect("from_sources returns valid parameters");
    }
    for line in text.lines() {
        if let Ok(spec) = line.parse::<SampleSpec>() {
            // Times of a small t_max: sorted, both ends included.
            let times = spec.times(1000);
            assert!(times.windows(2).all(|w| w[0] < w[1]));
            assert_eq!((times[0], *times.last().unwrap()), (0, 1000));
        }
    }
});
