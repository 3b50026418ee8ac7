//! A fast hasher for the front end's maps (names, declaration indices, IR node keys).
//!
//! std's SipHash with a random key costs ~20 instructions per 8 bytes hashed and was a fifth of
//! a large mission's `stlc check` (the IR's hash-consing hashes every node's key, and again on
//! every table growth). This is the multiply-rotate hash of rustc's `FxHasher`. Its keys come
//! from the mission file the user runs, so flooding is no concern, and nothing that the
//! front end prints depends on a map's iteration order (which SipHash's random key already
//! made different in every process).

use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// [`HashMap`] with [`FastHasher`]; build with `FastMap::default()`.
pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;
/// [`HashSet`] with [`FastHasher`]; build with `FastSet::default()`.
pub(crate) type FastSet<K> = HashSet<K, BuildHasherDefault<FastHasher>>;

/// rustc-hash's multiply-rotate hash, one word at a time.
#[derive(Clone, Copy, Default)]
pub(crate) struct FastHasher {
    hash: u64,
}

const SEED: u64 = 0xf135_7aea_2e62_a9c5;

impl FastHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.hash = self.hash.wrapping_add(word).wrapping_mul(SEED);
    }
}

impl Hasher for FastHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut w = [0u8; 8];
            w[..rest.len()].copy_from_slice(rest);
            // The length tells `ab` from `ab\0`.
            self.add(u64::from_le_bytes(w) ^ ((rest.len() as u64) << 59));
        }
    }

    #[inline]
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }

    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }

    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }

    #[inline]
    fn finish(&self) -> u64 {
        // hashbrown takes the bucket from the low bits and the tag from the top 7: the
        // multiplication leaves the best-mixed bits at the top, so bring some down.
        self.hash.rotate_left(26)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hash::{BuildHasher, Hash};

    fn h<T: Hash + ?Sized>(x: &T) -> u64 {
        BuildHasherDefault::<FastHasher>::default().hash_one(x)
    }

    #[test]
    fn distinct_keys_hash_apart() {
        assert_ne!(h("ab"), h("ab\0"));
        assert_ne!(h("drone"), h("drones"));
        assert_ne!(h(&[1u64, 2][..]), h(&[2u64, 1][..]));
        assert_ne!(h(&(0usize, 1usize)), h(&(1usize, 0usize)));
        let mut seen = FastSet::default();
        for i in 0..10_000u64 {
            assert!(seen.insert(h(&i)), "collision at {i}");
        }
    }

    #[test]
    fn maps_find_what_they_hold() {
        let mut m: FastMap<Vec<u64>, usize> = FastMap::default();
        for i in 0..1000usize {
            m.insert(vec![i as u64, (i * 7) as u64], i);
        }
        for i in 0..1000usize {
            assert_eq!(m.get(&[i as u64, (i * 7) as u64][..]), Some(&i));
        }
        assert_eq!(m.get(&[1u64, 8][..]), None);
    }
}
