//! LZF, the compression of PCL's `binary_compressed` PCD data.

/// LZF decompression (the format PCL's `binary_compressed` uses).
pub(crate) fn lzf_decompress(input: &[u8], out_len: usize) -> Result<Vec<u8>, &'static str> {
    let mut out = Vec::with_capacity(out_len);
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            if i + len > input.len() {
                return Err("literal run past the end of the input");
            }
            out.extend_from_slice(&input[i..i + len]);
            i += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(i).ok_or("truncated back-reference")? as usize;
                i += 1;
            }
            len += 2;
            let back = ((ctrl & 0x1f) << 8)
                + *input.get(i).ok_or("truncated back-reference")? as usize
                + 1;
            i += 1;
            if back > out.len() {
                return Err("back-reference before the start of the output");
            }
            let start = out.len() - back;
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
        if out.len() > out_len {
            return Err("output longer than announced");
        }
    }
    if out.len() != out_len {
        return Err("output shorter than announced");
    }
    Ok(out)
}

/// LZF "compression" with literal runs only: valid LZF that every decoder reads (used to
/// write `binary_compressed` test files; it does not compress).
#[cfg(test)]
pub(crate) fn lzf_literal(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() + input.len() / 32 + 1);
    for chunk in input.chunks(32) {
        out.push((chunk.len() - 1) as u8);
        out.extend_from_slice(chunk);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_and_back_references_decode() {
        let raw: Vec<u8> = (0..100u8).collect();
        assert_eq!(lzf_decompress(&lzf_literal(&raw), raw.len()).unwrap(), raw);
        // A back-reference (LZF's repeat).
        let out = lzf_decompress(&[2, b'a', b'b', b'c', 0x20, 2], 6).unwrap();
        assert_eq!(&out, b"abcabc");
        assert!(lzf_decompress(&[5, 1], 6).is_err());
        assert!(lzf_decompress(&[0x20, 9], 3).is_err());
        assert!(lzf_decompress(&[0, 1], 3).is_err());
    }
}
