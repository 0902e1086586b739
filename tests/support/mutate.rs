//! Mutators of scene (TOML) and packing (JSON) files, shared by the bounded mutation test
//! (`tests/mutation.rs`) and the fuzz campaign (`crates/cli/examples/fuzz_campaign/`):
//! byte flips, truncations, deleted lines or JSON elements, extreme numbers in place of the
//! file's numbers ([`mutate`]), and field-aware edits: a known scene key set to an extreme or
//! odd value ([`set_field`]), a JSON leaf replaced or an element deleted ([`mutate_json`]).
//! Deterministic: every choice comes from [`Rng`].
#![allow(dead_code)]

/// xorshift64*: a small deterministic generator.
pub struct Rng(pub u64);
impl Rng {
    /// The next pseudo-random number.
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// A number in 0..n (0 if n = 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Values put in place of a number.
pub const EXTREMES: [&str; 16] = [
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-300",
    "-1e-300",
    "nan",
    "inf",
    "-inf",
    "4294967296",
    "-1",
    "1e20",
    "[]",
    "[1.0, 2.0]",
    "\"x\"",
    "18446744073709551616",
];

/// Byte ranges of the numbers in `text`.
pub fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let c = text[i];
        let starts = c.is_ascii_digit()
            || (c == b'-' && text.get(i + 1).is_some_and(|d| d.is_ascii_digit()));
        let prev_ok = i == 0 || !(text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if starts && prev_ok {
            let s = i;
            i += 1;
            while i < text.len() && (text[i].is_ascii_digit() || b".eE+-".contains(&text[i])) {
                i += 1;
            }
            v.push((s, i));
        } else {
            i += 1;
        }
    }
    v
}

/// One to three byte-level edits of `orig` (`nums`: its number ranges, from [`numbers`]).
pub fn mutate(rng: &mut Rng, orig: &[u8], nums: &[(usize, usize)]) -> Vec<u8> {
    let mut b = orig.to_vec();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        match rng.below(6) {
            0 => {
                let k = rng.below(b.len());
                b[k] ^= 1 << rng.below(8);
            }
            1 => {
                let k = rng.below(b.len());
                b.truncate(k);
            }
            2 => {
                // delete a line (a TOML field) or a JSON element between commas
                let sep = if b.contains(&b'\n') && rng.below(2) == 0 {
                    b'\n'
                } else {
                    b','
                };
                let k = rng.below(b.len());
                let s = b[..k].iter().rposition(|&c| c == sep).map_or(0, |p| p + 1);
                let e = b[k..]
                    .iter()
                    .position(|&c| c == sep)
                    .map_or(b.len(), |p| k + p + 1);
                b.drain(s..e);
            }
            _ => {
                // an extreme number in place of a number of the original (positions shift only
                // after an earlier edit; then this is just another splice)
                if let Some(&(s, e)) = nums.get(rng.below(nums.len()))
                    && e <= b.len()
                {
                    let x = EXTREMES[rng.below(EXTREMES.len())];
                    b.splice(s..e, x.bytes());
                }
            }
        }
        if b.is_empty() {
            break;
        }
    }
    b
}

/// Odd values for [`set_field`], beyond [`EXTREMES`]: schemes, booleans, small and negative
/// numbers, tables where a value is expected.
pub const ODD_VALUES: [&str; 18] = [
    "\"explicit\"",
    "\"implicit\"",
    "\"adaptive\"",
    "\"bdf2\"",
    "true",
    "false",
    "1e-12",
    "1e-6",
    "0.5",
    "0.999",
    "1",
    "100",
    "1e6",
    "-273.15",
    "-1e6",
    "{}",
    "[[1.0]]",
    "\"\"",
];

/// The `(section, key)` pairs of a TOML text, from its `[section]` headers and `key = value`
/// lines (also commented-out ones, `# key = value`, as `frostdem scene --default` prints the
/// optional keys); keys before any header have section "".
pub fn toml_keys(text: &str) -> Vec<(String, String)> {
    let mut section = String::new();
    let mut keys = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            section = h.trim_matches(['[', ']']).trim().to_string();
            continue;
        }
        let l = l.trim_start_matches('#').trim();
        if let Some((k, _)) = l.split_once('=') {
            let k = k.trim();
            if !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                let pair = (section.clone(), k.to_string());
                if !keys.contains(&pair) {
                    keys.push(pair);
                }
            }
        }
    }
    keys
}

/// Sets one key of `keys` in `text` to an extreme or odd value: the key's line in its section is
/// replaced, or the line is added under the section's header, or the section is appended.
pub fn set_field(rng: &mut Rng, text: &str, keys: &[(String, String)]) -> String {
    if keys.is_empty() {
        return text.to_string();
    }
    let (section, key) = &keys[rng.below(keys.len())];
    let value = if rng.below(2) == 0 {
        EXTREMES[rng.below(EXTREMES.len())]
    } else {
        ODD_VALUES[rng.below(ODD_VALUES.len())]
    };
    let new_line = format!("{key} = {value}");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut current = String::new();
    let mut header_at = if section.is_empty() { Some(0) } else { None };
    for (i, line) in lines.iter().enumerate() {
        let l = line.trim();
        if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            current = h.trim_matches(['[', ']']).trim().to_string();
            if current == *section {
                header_at = Some(i + 1);
            }
            continue;
        }
        if current == *section && l.split_once('=').is_some_and(|(k, _)| k.trim() == key) {
            lines[i] = new_line;
            return lines.join("\n") + "\n";
        }
    }
    match header_at {
        Some(at) => lines.insert(if section.is_empty() { 0 } else { at }, new_line),
        None => {
            lines.push(format!("[{section}]"));
            lines.push(new_line);
        }
    }
    lines.join("\n") + "\n"
}

/// JSON values put in place of a packing file's leaf.
const JSON_VALUES: [&str; 16] = [
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-300",
    "-1",
    "4294967296",
    "18446744073709551616",
    "-9223372036854775809",
    "1e20",
    "null",
    "true",
    "\"x\"",
    "[]",
    "{}",
    "0.5",
];

/// One to three structural edits of a JSON document: a leaf replaced by an extreme value, an
/// array element or object key deleted, an array element duplicated, two array elements of one
/// array swapped. Returns the edited document as bytes (unchanged bytes if `orig` is not JSON).
pub fn mutate_json(rng: &mut Rng, orig: &serde_json::Value) -> Vec<u8> {
    use serde_json::Value;
    fn count(v: &Value) -> usize {
        1 + match v {
            Value::Array(a) => a.iter().map(count).sum(),
            Value::Object(o) => o.values().map(count).sum(),
            _ => 0,
        }
    }
    /// The node number `k` (pre-order) of `v`.
    fn nth<'a>(v: &'a mut Value, k: &mut usize) -> Option<&'a mut Value> {
        if *k == 0 {
            return Some(v);
        }
        *k -= 1;
        match v {
            Value::Array(a) => a.iter_mut().find_map(|x| nth(x, k)),
            Value::Object(o) => o.values_mut().find_map(|x| nth(x, k)),
            _ => None,
        }
    }
    let mut doc = orig.clone();
    for _ in 0..1 + rng.below(3) {
        // A node drawn uniformly would nearly always be inside `particles` or `contacts`:
        // one time in three, a top-level field first, then a node inside it.
        let mut k = match &doc {
            Value::Object(o) if !o.is_empty() && rng.below(3) == 0 => {
                let key = rng.below(o.len());
                let before: usize = o.values().take(key).map(count).sum();
                let inside = o.values().nth(key).map_or(1, count);
                1 + before + rng.below(inside)
            }
            _ => rng.below(count(&doc)),
        };
        let choice = rng.below(4);
        let Some(node) = nth(&mut doc, &mut k) else {
            continue;
        };
        match (choice, &mut *node) {
            (0, Value::Array(a)) if !a.is_empty() => {
                let i = rng.below(a.len());
                a.remove(i);
            }
            (1, Value::Array(a)) if !a.is_empty() => {
                let i = rng.below(a.len());
                let x = a[i].clone();
                a.insert(rng.below(a.len() + 1), x);
            }
            (2, Value::Array(a)) if a.len() > 1 => {
                let (i, j) = (rng.below(a.len()), rng.below(a.len()));
                a.swap(i, j);
            }
            (0 | 1, Value::Object(o)) if !o.is_empty() => {
                let key = o.keys().nth(rng.below(o.len())).cloned().unwrap();
                o.remove(&key);
            }
            _ => {
                let text = JSON_VALUES[rng.below(JSON_VALUES.len())];
                *node = serde_json::from_str(text).unwrap_or(Value::Null);
            }
        }
    }
    serde_json::to_vec(&doc).unwrap_or_default()
}
