//! Provenance: every output of jawcad carries the version, the digests of its inputs and every
//! parameter, so a result can be traced and re-run.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The SHA-256 of a byte slice as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in d.iter() {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// One input of a computation and its digest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct InputDigest {
    /// The path as given by the user.
    pub path: String,
    /// SHA-256 of the file's bytes, lower-case hex.
    pub sha256: String,
}

/// What made an output: tool version, inputs and all parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Always `"jawcad"`.
    pub tool: String,
    /// The jawcad version ([`crate::VERSION`]).
    pub version: String,
    /// The command or library operation, for example `"mesh repair"`.
    pub operation: String,
    /// The inputs with their digests.
    pub inputs: Vec<InputDigest>,
    /// Every parameter, as given or defaulted.
    pub parameters: serde_json::Value,
}

impl Provenance {
    /// A record for `operation` with the given parameters and no inputs yet.
    pub fn new(operation: &str, parameters: serde_json::Value) -> Self {
        Provenance {
            tool: "jawcad".into(),
            version: crate::VERSION.into(),
            operation: operation.into(),
            inputs: Vec::new(),
            parameters,
        }
    }

    /// Adds an input whose bytes are already in memory.
    pub fn with_input(mut self, path: &str, bytes: &[u8]) -> Self {
        self.inputs.push(InputDigest { path: path.into(), sha256: sha256_hex(bytes) });
        self
    }

    /// A one-line summary for file headers that hold text (STL header, PLY and OBJ comments).
    pub fn one_line(&self) -> String {
        let mut s = format!("{} {} {}", self.tool, self.version, self.operation);
        for i in &self.inputs {
            s.push_str(&format!(" {}:{}", i.path, &i.sha256[..12.min(i.sha256.len())]));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_abc_matches_fips_180_2_example() {
        // FIPS 180-2, appendix B.1.
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
}
