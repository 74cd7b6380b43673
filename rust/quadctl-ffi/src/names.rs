//! Names passed from C: NUL-terminated strings, read with a bound so that a missing terminator
//! cannot make the library scan the whole memory.

use core::ffi::c_char;

/// Longest name accepted, in bytes without the terminator. The longest shipped name is 12.
pub const MAX_NAME: usize = 63;

/// The C string at `p` (not null) as UTF-8 text, or `None` when it is longer than
/// [`MAX_NAME`] bytes or not UTF-8 (no shipped name is either, so the caller reports it as an
/// unknown name).
///
/// # Safety
/// `p` must point to a readable NUL-terminated string, or to at least `MAX_NAME + 1` readable
/// bytes.
pub unsafe fn read<'a>(p: *const c_char) -> Option<&'a str> {
    let bytes = p.cast::<u8>();
    let mut len = 0;
    // SAFETY: the caller guarantees the bytes up to the terminator (or MAX_NAME + 1) are readable.
    while unsafe { bytes.add(len).read() } != 0 {
        len += 1;
        if len > MAX_NAME {
            return None;
        }
    }
    // SAFETY: `len` bytes from `bytes` were just read.
    core::str::from_utf8(unsafe { core::slice::from_raw_parts(bytes, len) }).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_utf8_names() {
        assert_eq!(
            unsafe { read(c"rbfnn-intsmc".as_ptr()) },
            Some("rbfnn-intsmc")
        );
        assert_eq!(unsafe { read(c"".as_ptr()) }, Some(""));
        let long = [b'a'; MAX_NAME + 1];
        // Not terminated within the bound: refused after MAX_NAME + 1 bytes, never read further.
        assert_eq!(unsafe { read(long.as_ptr().cast()) }, None);
        let mut exact = [b'a'; MAX_NAME + 1];
        exact[MAX_NAME] = 0;
        assert_eq!(
            unsafe { read(exact.as_ptr().cast()) }.map(str::len),
            Some(MAX_NAME)
        );
        let latin1 = [0xE9u8, 0];
        assert_eq!(unsafe { read(latin1.as_ptr().cast()) }, None);
    }
}
