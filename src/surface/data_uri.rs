//! `data:` URIs as glTF embeds buffers and images (RFC 2397, base64 only): the media type
//! checked against what the reader accepts, the decoded size capped before anything is
//! allocated, and a bad character named by its position in the URI.

/// What is wrong with a `data:` URI, as a sentence naming the position where there is one.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DataUriError(pub String);

/// Decodes `uri` (`data:MEDIA[;params];base64,PAYLOAD`) into its media type and bytes.
/// `accepted` lists the media types the caller reads (an empty media type is refused too);
/// `cap` bounds the decoded length, checked from the payload's length before decoding.
pub fn decode(uri: &str, accepted: &[&str], cap: u64) -> Result<(String, Vec<u8>), DataUriError> {
    let fail = |m: String| Err(DataUriError(m));
    let Some(rest) = uri.strip_prefix("data:") else {
        return fail("is not a data: URI".into());
    };
    let Some(comma) = rest.find(',') else {
        return fail("data: URI has no ',' before its payload".into());
    };
    let (header, payload) = (&rest[..comma], &rest[comma + 1..]);
    // The payload's first character, counted from the URI's start (0-based, as editors show
    // columns minus one); the header is ASCII up to here or the split above would differ.
    let start = "data:".len() + comma + 1;
    let mut params = header.split(';');
    let media = params.next().unwrap_or("").trim().to_ascii_lowercase();
    if !params.any(|p| p.trim().eq_ignore_ascii_case("base64")) {
        return fail(format!(
            "data: URI \"{}\" is not base64-encoded (glTF embeds data as `data:MEDIA;base64,...`)",
            clip(header)
        ));
    }
    if !accepted.contains(&media.as_str()) {
        let shown = if media.is_empty() { "none".to_string() } else { media };
        return fail(format!(
            "data: URI has media type {shown}; expected {}",
            accepted.join(" or ")
        ));
    }
    let body = payload.trim_end_matches('=');
    let padding = payload.len() - body.len();
    let decoded = body.len() as u64 / 4 * 3 + [0, 0, 1, 2][body.len() % 4];
    if decoded > cap {
        return fail(format!(
            "data: URI decodes to {decoded} bytes, over relief's cap of {cap}"
        ));
    }
    if padding > 2 || body.len() % 4 == 1 || (padding > 0 && (body.len() + padding) % 4 != 0) {
        return fail(format!(
            "data: URI's base64 payload has a bad length ({} characters, {padding} of them '=' padding)",
            payload.len()
        ));
    }
    let mut out = Vec::with_capacity(decoded as usize);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in body.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => {
                let shown = body[i..].chars().next().unwrap_or('?');
                return fail(format!(
                    "data: URI has {shown:?} at character {} (payload character {i}), which is not base64 (A-Z a-z 0-9 + / and '=' padding at the end)",
                    start + i
                ));
            }
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Ok((media, out))
}

/// At most 60 characters of a header, for messages.
fn clip(s: &str) -> String {
    match s.char_indices().nth(60) {
        Some((i, _)) => format!("{}...", &s[..i]),
        None => s.to_string(),
    }
}

/// Media types of glTF buffers.
pub const BUFFER_TYPES: [&str; 2] = ["application/octet-stream", "application/gltf-buffer"];
/// Media types of the images relief reads.
pub const IMAGE_TYPES: [&str; 2] = ["image/png", "image/jpeg"];

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(uri: &str) -> Vec<u8> {
        decode(uri, &BUFFER_TYPES, 1 << 20).unwrap().1
    }

    #[test]
    fn decodes_rfc_4648_vectors() {
        // RFC 4648 section 10.
        for (text, b64) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let uri = format!("data:application/octet-stream;base64,{b64}");
            assert_eq!(ok(&uri), text.as_bytes(), "{b64}");
        }
        assert_eq!(ok("data:application/gltf-buffer;base64,+/8="), [0xfb, 0xff]);
    }

    #[test]
    fn bad_input_is_named() {
        let e = decode("data:application/octet-stream;base64,Zm9v!mFy", &BUFFER_TYPES, 100).unwrap_err();
        assert!(e.0.contains("'!' at character 41 (payload character 4)"), "{e}");
        let e = decode("data:image/gif;base64,R0lG", &IMAGE_TYPES, 100).unwrap_err();
        assert!(
            e.0.contains("media type image/gif; expected image/png or image/jpeg"),
            "{e}"
        );
        let e = decode("data:image/png,abc", &IMAGE_TYPES, 100).unwrap_err();
        assert!(e.0.contains("not base64-encoded"), "{e}");
        let e = decode("data:image/png;base64,Zm9vYmFy", &IMAGE_TYPES, 5).unwrap_err();
        assert!(e.0.contains("decodes to 6 bytes, over relief's cap of 5"), "{e}");
        let e = decode("data:image/png;base64,Zm9vY", &IMAGE_TYPES, 100).unwrap_err();
        assert!(e.0.contains("bad length"), "{e}");
        let e = decode("data:image/png;base64,Zg=", &IMAGE_TYPES, 100).unwrap_err();
        assert!(e.0.contains("bad length"), "{e}");
    }
}
