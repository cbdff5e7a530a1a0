//! Fuzzes the decoded content of checkpoints, behind a valid checksum: the
//! input drives edits of the JSON document of a real checkpoint (one of
//! `fuzz/seeds/`), the edited document is re-signed (a fresh CRC-32 and
//! length, format version 1 or 2) and read as `cellagg resume` reads it:
//! decode, restore (every field checked with the rules of a fresh run),
//! list the sample times of its run settings, then one sweep with every
//! invariant checked. Any outcome but a value or an error (a panic, an
//! overflow, a hang past libFuzzer's `-timeout`) is a bug.
//!
//! Edits (up to 8): replace a value anywhere in the tree with an integer
//! from a list of edge values, a float, a string, a bool, null, an empty
//! array or object, or a copy of another value of the tree; remove an
//! object key or an array element; duplicate or swap array elements.
#![no_main]

use cellagg::io::checkpoint::Checkpoint;
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use serde_json::Value;

const SEEDS: [&[u8]; 5] = [
    include_bytes!("../seeds/kmc.ckpt"),
    include_bytes!("../seeds/sweep.ckpt"),
    include_bytes!("../seeds/sweep-random-walls.ckpt"),
    include_bytes!("../seeds/v1-kmc.ckpt"),
    include_bytes!("../seeds/v1-sweep.ckpt"),
];

const INTEGERS: [i128; 16] = [
    0,
    1,
    -1,
    2,
    7,
    10,
    255,
    1000,
    1001,
    4294967295,
    4294967296,
    46340,
    46341,
    9007199254740992,
    18446744073709551615,
    -9223372036854775808,
];

/// The payload of a seed (the bytes after the header line) and its version.
fn payload(file: &[u8]) -> (u32, &[u8]) {
    let end = file
        .iter()
        .position(|&b| b == b'\n')
        .expect("a header line");
    let version = if file[..end].windows(9).any(|w| w == b"version=1") {
        1
    } else {
        2
    };
    (version, &file[end + 1..])
}

/// Every value of the tree, depth first (the root first).
fn count(v: &Value) -> usize {
    1 + match v {
        Value::Array(a) => a.iter().map(count).sum(),
        Value::Object(o) => o.values().map(count).sum(),
        _ => 0,
    }
}

/// The `i`-th value of the tree, depth first.
fn nth(v: &mut Value, i: usize) -> Option<&mut Value> {
    if i == 0 {
        return Some(v);
    }
    let mut i = i - 1;
    let children: Vec<&mut Value> = match v {
        Value::Array(a) => a.iter_mut().collect(),
        Value::Object(o) => o.values_mut().collect(),
        _ => return None,
    };
    for c in children {
        let n = count(c);
        if i < n {
            return nth(c, i);
        }
        i -= n;
    }
    None
}

fn edge_value(u: &mut Unstructured<'_>, doc: &Value) -> Result<Value> {
    Ok(match u.int_in_range(0..=9)? {
        0 | 1 => {
            let n = INTEGERS[u.choose_index(INTEGERS.len())?];
            serde_json::from_str(&n.to_string()).expect("an integer literal")
        }
        2 => Value::from(u.arbitrary::<u32>()? as u64),
        3 => Value::from(u.arbitrary::<i64>()?),
        4 => {
            let f: f64 = u.arbitrary()?;
            serde_json::Number::from_f64(f).map_or(Value::Null, Value::Number)
        }
        5 => Value::from(u.arbitrary::<String>()?),
        6 => Value::from(u.arbitrary::<bool>()?),
        7 => Value::Null,
        8 => {
            if u.arbitrary()? {
                Value::Array(Vec::new())
            } else {
                Value::Object(Default::default())
            }
        }
        _ => {
            let mut copy = doc.clone();
            let i = u.choose_index(count(doc))?;
            nth(&mut copy, i).map(|v| v.take()).unwrap_or(Value::Null)
        }
    })
}

fn edit(u: &mut Unstructured<'_>, doc: &mut Value) -> Result<()> {
    let i = u.choose_index(count(doc))?;
    let kind = u.int_in_range(0..=4)?;
    let replacement = edge_value(u, doc)?;
    let Some(target) = nth(doc, i) else {
        return Ok(());
    };
    match (kind, target) {
        (1, Value::Object(o)) if !o.is_empty() => {
            let k = o.keys().nth(u.choose_index(o.len())?).cloned();
            if let Some(k) = k {
                o.remove(&k);
            }
        }
        (1..=3, Value::Array(a)) if !a.is_empty() => {
            let j = u.choose_index(a.len())?;
            match kind {
                1 => {
                    a.remove(j);
                }
                2 => {
                    let dup = a[j].clone();
                    a.insert(j, dup);
                }
                _ => {
                    let k = u.choose_index(a.len())?;
                    a.swap(j, k);
                }
            }
        }
        (_, target) => *target = replacement,
    }
    Ok(())
}

fn signed(version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = format!(
        "CELLAGG kind=checkpoint version={version} bytes={} crc32={:08x}\n",
        payload.len(),
        crc32fast::hash(payload)
    )
    .into_bytes();
    out.extend_from_slice(payload);
    out
}

fn run(data: &[u8]) -> Result<()> {
    let mut u = Unstructured::new(data);
    let (version, payload) = payload(SEEDS[u.choose_index(SEEDS.len())?]);
    let mut doc: Value = serde_json::from_slice(payload).expect("a seed decodes");
    for _ in 0..u.int_in_range(1..=8)? {
        edit(&mut u, &mut doc)?;
    }
    let version = if u.arbitrary::<u8>()? < 16 {
        3 - version
    } else {
        version
    };
    let bytes = signed(version, &serde_json::to_vec(&doc).expect("JSON"));
    let Ok(ck) = Checkpoint::decode(&bytes) else {
        return Ok(());
    };
    // Keep allocations small: a valid L may ask for 2^31 sites.
    if ck.params.l > 64 {
        return Ok(());
    }
    if let Ok(mut sim) = ck.restore() {
        // What a resume lists before it runs: bounded by the checks.
        let times = ck.samples.times(ck.params.t_max);
        assert!(times.len() as u64 <= cellagg::observe::schedule::MAX_SAMPLES + 2);
        let t = sim.time();
        sim.advance(t + 1.0);
        sim.check_invariants()
            .expect("a restored simulation stays consistent");
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let _ = run(data);
});
