//! Random streams. Every random draw in trackdet comes from a `ChaCha8Rng` whose 32-byte seed is
//! the SHA-256 of a labelled path, e.g. (seed, "scenario", name, "policy", name, "realisation",
//! 7, "profile/vertical"). A stream therefore depends only on what it is for, never on thread
//! order, thread count or shard, and adding a new stream never shifts an existing one.
//!
//! Owns nothing else; depends on nothing in the crate.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use sha2::{Digest, Sha256};

/// One component of a stream path.
#[derive(Debug, Clone, Copy)]
pub enum Label<'a> {
    /// A name (policy, channel, stage).
    Text(&'a str),
    /// An index or seed.
    Number(u64),
}

impl<'a> From<&'a str> for Label<'a> {
    fn from(text: &'a str) -> Self {
        Label::Text(text)
    }
}

impl From<u64> for Label<'_> {
    fn from(number: u64) -> Self {
        Label::Number(number)
    }
}

/// The generator for the stream named by `seed` and `path`. The encoding is length-prefixed
/// and typed, so ("ab", "c") and ("a", "bc") give different streams.
pub fn stream(seed: u64, path: &[Label]) -> ChaCha8Rng {
    let mut hash = Sha256::new();
    hash.update(b"trackdet-stream-v1");
    hash.update(seed.to_le_bytes());
    for label in path {
        match label {
            Label::Text(text) => {
                hash.update([0u8]);
                hash.update((text.len() as u64).to_le_bytes());
                hash.update(text.as_bytes());
            }
            Label::Number(number) => {
                hash.update([1u8]);
                hash.update(number.to_le_bytes());
            }
        }
    }
    let digest: [u8; 32] = hash.finalize().into();
    ChaCha8Rng::from_seed(digest)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let draw = |seed, path: &[Label]| stream(seed, path).random::<u64>();
        let a = draw(1, &["profile/vertical".into()]);
        assert_eq!(a, draw(1, &["profile/vertical".into()]));
        assert_ne!(a, draw(2, &["profile/vertical".into()]));
        assert_ne!(a, draw(1, &["profile/lateral".into()]));
        assert_ne!(
            draw(1, &["ab".into(), "c".into()]),
            draw(1, &["a".into(), "bc".into()])
        );
        assert_ne!(draw(1, &[Label::Number(7)]), draw(1, &[Label::Text("7")]));
    }
}
