//! The checksum a checkpoint carries in its metadata: 64-bit FNV-1a over a canonical
//! encoding of every tensor (name, dtype, shape, little-endian bytes, in name order) and
//! every other metadata entry (in key order), each field prefixed with its length so that
//! no two different contents encode alike. It detects accidental corruption and edits
//! (any change of one bit changes it); it is not a cryptographic signature.

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
#[derive(Clone, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// `bytes` prefixed with its length (so that field boundaries are part of the hash).
    pub fn field(&mut self, bytes: &[u8]) {
        self.write(&(bytes.len() as u64).to_le_bytes());
        self.write(bytes);
    }

    pub fn finish(&self) -> u64 {
        self.0
    }

    /// The value stored in the metadata: `fnv1a64:` and 16 hex digits.
    pub fn tag(&self) -> String {
        format!("fnv1a64:{:016x}", self.0)
    }
}

/// The checksum of named tensors `(name, dtype, shape, bytes)` (any order: they are sorted
/// by name) and of `metadata` without the entry `skip`.
pub fn checksum<'a>(
    tensors: impl IntoIterator<Item = (&'a str, &'a str, &'a [usize], &'a [u8])>,
    metadata: impl IntoIterator<Item = (&'a String, &'a String)>,
    skip: &str,
) -> String {
    let mut t: Vec<_> = tensors.into_iter().collect();
    t.sort_by(|a, b| a.0.cmp(b.0));
    let mut m: Vec<_> = metadata.into_iter().filter(|(k, _)| *k != skip).collect();
    m.sort();
    let mut h = Fnv64::default();
    h.write(&(t.len() as u64).to_le_bytes());
    for (name, dtype, shape, data) in t {
        h.field(name.as_bytes());
        h.field(dtype.as_bytes());
        let dims: Vec<u8> = shape
            .iter()
            .flat_map(|&d| (d as u64).to_le_bytes())
            .collect();
        h.field(&dims);
        h.field(data);
    }
    h.write(&(m.len() as u64).to_le_bytes());
    for (k, v) in m {
        h.field(k.as_bytes());
        h.field(v.as_bytes());
    }
    h.tag()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_known_values() {
        // The reference values of the FNV specification (draft-eastlake-fnv, test vectors).
        let hash = |s: &str| {
            let mut h = Fnv64::default();
            h.write(s.as_bytes());
            h.finish()
        };
        assert_eq!(hash(""), 0xcbf29ce484222325);
        assert_eq!(hash("a"), 0xaf63dc4c8601ec8c);
        assert_eq!(hash("foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn order_of_tensors_does_not_matter_but_every_field_does() {
        let (a, b) = ([1u8, 2], [3u8]);
        let meta = [("algo".to_string(), "ppo".to_string())];
        let m = || meta.iter().map(|(k, v)| (k, v));
        let one = checksum(
            [
                ("a", "F32", &[2][..], &a[..]),
                ("b", "F32", &[1][..], &b[..]),
            ],
            m(),
            "",
        );
        let two = checksum(
            [
                ("b", "F32", &[1][..], &b[..]),
                ("a", "F32", &[2][..], &a[..]),
            ],
            m(),
            "",
        );
        assert_eq!(one, two);
        let moved = checksum(
            [
                ("a", "F32", &[1][..], &a[..1]),
                ("b", "F32", &[2][..], &[2, 3][..]),
            ],
            m(),
            "",
        );
        assert_ne!(one, moved);
        let no_meta = checksum(
            [
                ("a", "F32", &[2][..], &a[..]),
                ("b", "F32", &[1][..], &b[..]),
            ],
            [],
            "",
        );
        assert_ne!(one, no_meta);
        let skipped = checksum(
            [
                ("a", "F32", &[2][..], &a[..]),
                ("b", "F32", &[1][..], &b[..]),
            ],
            m(),
            "algo",
        );
        assert_eq!(skipped, no_meta);
    }
}
