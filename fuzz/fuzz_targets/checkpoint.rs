//! Fuzzes the checkpoint reader: the whole file (header, length, checksum)
//! when the input starts like one, otherwise the JSON payload alone, so that
//! the fuzzer also reaches the payload checks behind the checksum. A payload
//! that decodes is restored (every consistency check) and, when accepted,
//! advanced by one sweep: an accepted checkpoint must be safe to run.
#![no_main]

use cellagg::io::checkpoint::Checkpoint;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let decoded = if data.starts_with(b"CELLAGG") {
        Checkpoint::decode(data)
    } else {
        Checkpoint::decode_payload(data)
    };
    let Ok(ck) = decoded else { return };
    // Keep allocations small: a valid L may ask for 2^31 sites.
    if ck.params.l > 64 {
        return;
    }
    if let Ok(mut sim) = ck.restore() {
        let t = sim.time();
        sim.advance(t + 1.0);
        sim.state.check_invariants().expect("a restored state stays consistent");
    }
});
