//! DICOM transfer syntaxes (PS3.5 section 10 and Annex A; names and UIDs from the registry in PS3.6
//! Annex A) and which of them this build decodes.
//!
//! Uncompressed syntaxes (implicit and explicit VR little endian, explicit VR big endian, deflated
//! explicit VR little endian) and RLE lossless are decoded by this crate's own code. JPEG baseline,
//! extended (8-bit) and lossless need the cargo feature `codecs`, JPEG 2000 the feature `jpeg2000`
//! (both off by default for their cold-build cost; pure-Rust decoders from dicom-rs' transfer-syntax
//! registry). JPEG-LS, JPEG XL, 12-bit JPEG extended, MPEG and
//! HEVC video are refused with an error naming the syntax.

/// Implicit VR little endian, the DICOM default.
pub const IMPLICIT_VR_LE: &str = "1.2.840.10008.1.2";
/// Explicit VR little endian.
pub const EXPLICIT_VR_LE: &str = "1.2.840.10008.1.2.1";
/// Deflated explicit VR little endian.
pub const DEFLATED_EXPLICIT_VR_LE: &str = "1.2.840.10008.1.2.1.99";
/// Explicit VR big endian (retired).
pub const EXPLICIT_VR_BE: &str = "1.2.840.10008.1.2.2";
/// RLE lossless.
pub const RLE_LOSSLESS: &str = "1.2.840.10008.1.2.5";

/// How a transfer syntax is decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Decoding {
    /// Native pixels; dataset little endian (`explicit` VR or not).
    NativeLe { explicit: bool },
    /// Native pixels, explicit VR big endian.
    NativeBe,
    /// The dataset after the file meta information is deflate-compressed (RFC 1951), explicit VR LE.
    Deflated,
    /// Encapsulated RLE lossless (PS3.5 Annex G), decoded here.
    Rle,
    /// Encapsulated, decoded by the `codecs` feature.
    Codec,
    /// Encapsulated, no decoder.
    Undecodable,
}

/// The name of a transfer syntax (PS3.6 Annex A), and how it is decoded.
pub(crate) fn lookup(uid: &str) -> (&'static str, Decoding) {
    use Decoding::*;
    match uid {
        IMPLICIT_VR_LE => ("Implicit VR Little Endian", NativeLe { explicit: false }),
        EXPLICIT_VR_LE => ("Explicit VR Little Endian", NativeLe { explicit: true }),
        DEFLATED_EXPLICIT_VR_LE => ("Deflated Explicit VR Little Endian", Deflated),
        EXPLICIT_VR_BE => ("Explicit VR Big Endian", NativeBe),
        RLE_LOSSLESS => ("RLE Lossless", Rle),
        "1.2.840.10008.1.2.4.50" => ("JPEG Baseline (Process 1)", Codec),
        "1.2.840.10008.1.2.4.51" => ("JPEG Extended (Process 2 & 4)", Codec),
        "1.2.840.10008.1.2.4.57" => ("JPEG Lossless, Non-Hierarchical (Process 14)", Codec),
        "1.2.840.10008.1.2.4.70" => (
            "JPEG Lossless, Non-Hierarchical, First-Order Prediction (Process 14 [Selection Value 1])",
            Codec,
        ),
        "1.2.840.10008.1.2.4.80" => ("JPEG-LS Lossless Image Compression", Undecodable),
        "1.2.840.10008.1.2.4.81" => ("JPEG-LS Lossy (Near-Lossless) Image Compression", Undecodable),
        "1.2.840.10008.1.2.4.90" => ("JPEG 2000 Image Compression (Lossless Only)", Codec),
        "1.2.840.10008.1.2.4.91" => ("JPEG 2000 Image Compression", Codec),
        "1.2.840.10008.1.2.4.201" => {
            ("High-Throughput JPEG 2000 Image Compression (Lossless Only)", Undecodable)
        }
        "1.2.840.10008.1.2.4.202" => {
            ("High-Throughput JPEG 2000 with RPCL Options Image Compression (Lossless Only)", Undecodable)
        }
        "1.2.840.10008.1.2.4.203" => ("High-Throughput JPEG 2000 Image Compression", Undecodable),
        "1.2.840.10008.1.2.4.100"
        | "1.2.840.10008.1.2.4.101"
        | "1.2.840.10008.1.2.4.102"
        | "1.2.840.10008.1.2.4.103"
        | "1.2.840.10008.1.2.4.104"
        | "1.2.840.10008.1.2.4.105"
        | "1.2.840.10008.1.2.4.106" => ("MPEG video", Undecodable),
        "1.2.840.10008.1.2.4.107" | "1.2.840.10008.1.2.4.108" => ("HEVC/H.265 video", Undecodable),
        "1.2.840.10008.1.2.4.110" | "1.2.840.10008.1.2.4.111" | "1.2.840.10008.1.2.4.112" => {
            ("JPEG XL", Undecodable)
        }
        _ => ("unknown", Undecodable),
    }
}

/// Why a syntax cannot be decoded, for the error message.
pub(crate) fn hint(uid: &str) -> String {
    match lookup(uid) {
        (name, Decoding::Codec) if name.starts_with("JPEG 2000") => {
            "decoded only with the cargo feature `jpeg2000` of jawcad-dicom (cargo build --features jawcad-dicom/jpeg2000)".into()
        }
        (_, Decoding::Codec) => {
            "decoded only with the cargo feature `codecs` of jawcad-dicom (cargo build --features jawcad-dicom/codecs)".into()
        }
        ("unknown", _) => "not a transfer syntax in the DICOM registry (PS3.6 Annex A)".into(),
        (name, _) if name.starts_with("JPEG-LS") => {
            "no pure-Rust JPEG-LS decoder is linked; convert the series (e.g. gdcmconv --raw) first".into()
        }
        _ => "no decoder for it is linked; convert the series to an uncompressed syntax (e.g. gdcmconv --raw) first".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_syntaxes_are_named() {
        assert_eq!(lookup(RLE_LOSSLESS), ("RLE Lossless", Decoding::Rle));
        assert_eq!(lookup("1.2.840.10008.1.2.4.80").0, "JPEG-LS Lossless Image Compression");
        assert_eq!(lookup("1.2.3.4").0, "unknown");
        assert!(hint("1.2.3.4").contains("registry"));
    }
}
