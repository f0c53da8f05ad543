//! Short UTF-8 texts in fixed-size byte arrays, as the headers carry them.

/// Writes `text` into `dst`, cut at a character boundary to fit, the rest
/// zeroed; gives the number of bytes written.
pub fn write_text(dst: &mut [u8], text: &str) -> u32 {
    let mut end = text.len().min(dst.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    dst[..end].copy_from_slice(&text.as_bytes()[..end]);
    dst[end..].fill(0);
    end as u32
}

/// The text of the first `len` bytes of `src` (clamped to its size), with
/// bytes that are not UTF-8 replaced.
pub fn read_text(src: &[u8], len: u32) -> String {
    let end = (len as usize).min(src.len());
    String::from_utf8_lossy(&src[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_texts_are_cut_at_a_character_boundary() {
        let mut dst = [0xffu8; 4];
        assert_eq!(write_text(&mut dst, "aéé"), 3);
        assert_eq!(&dst, &[b'a', 0xc3, 0xa9, 0]);
        assert_eq!(read_text(&dst, 3), "aé");
        assert_eq!(read_text(&dst, 99), "aé\0");
    }
}
