//! Fixed-size framing of the pipeline's `#[repr(C)]` messages over byte streams (Unix domain
//! and TCP sockets): a frame is exactly the message's bytes, as in shared memory, so the
//! sockets carry the same payload as iceoryx2 and nothing is serialised.

use std::io::{self, Read, Write};

use ipc_types::{Command, GoalSet, HandPose, Intent};

/// The largest frame: the goal set (3600 bytes at 128 goals), with room to spare.
pub const MAX_FRAME: usize = 4096;

const _: () = assert!(
    std::mem::size_of::<GoalSet>() <= MAX_FRAME
        && std::mem::size_of::<Intent>() <= MAX_FRAME
        && std::mem::size_of::<HandPose>() <= MAX_FRAME
        && std::mem::size_of::<Command>() <= MAX_FRAME
);

/// A message that may be sent as its raw bytes.
///
/// # Safety
/// Implementors must be `#[repr(C)]`, without padding, and valid for every bit pattern
/// (only integers, floats and arrays of them), so any received bytes form a valid value.
pub unsafe trait Frame: Copy {
    const SIZE: usize = std::mem::size_of::<Self>();
}

// SAFETY: all four are #[repr(C)] structs of u64/u32/f64 fields and arrays of them whose
// layout (no padding) is asserted by ipc_types' layout tests and `no_padding` below.
unsafe impl Frame for HandPose {}
unsafe impl Frame for GoalSet {}
unsafe impl Frame for Intent {}
unsafe impl Frame for Command {}

/// The bytes of `value`.
#[inline]
pub fn as_bytes<T: Frame>(value: &T) -> &[u8] {
    // SAFETY: T is plain old data without padding (the Frame contract); the slice borrows
    // `value` and covers exactly its size.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), T::SIZE) }
}

/// Writes one frame with a single `write_all` (one system call for these sizes).
#[inline]
pub fn write_frame<T: Frame>(w: &mut impl Write, value: &T) -> io::Result<()> {
    w.write_all(as_bytes(value))
}

/// Reads one frame. `Ok(None)` on a clean end of stream before the frame's first byte; an
/// `UnexpectedEof` error when the stream ends inside a frame (a truncated message).
#[inline]
pub fn read_frame<T: Frame>(r: &mut impl Read) -> io::Result<Option<T>> {
    let mut buf = [0u8; MAX_FRAME];
    assert!(T::SIZE <= buf.len(), "frame larger than the read buffer");
    let buf = &mut buf[..T::SIZE];
    let mut filled = 0;
    while filled < T::SIZE {
        match r.read(&mut buf[filled..]) {
            Ok(0) if filled == 0 => return Ok(None),
            Ok(0) => {
                return Err(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    format!(
                        "stream ended after {filled} of {} bytes of a frame",
                        T::SIZE
                    ),
                ))
            }
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    // SAFETY: `buf` holds T::SIZE bytes and every bit pattern is a valid T (Frame contract);
    // read_unaligned because the byte buffer has no alignment guarantee.
    Ok(Some(unsafe {
        std::ptr::read_unaligned(buf.as_ptr().cast::<T>())
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_padding() {
        // Sum of field sizes equals the struct size (field lists from ipc_types).
        assert_eq!(HandPose::SIZE, 8 + 8 + 24 + 32 + 4 + 4);
        let n = ipc_types::MAX_GOALS;
        assert_eq!(GoalSet::SIZE, 8 + 4 + 4 + 4 * n + 24 * n);
        assert_eq!(Intent::SIZE, 4 * 8 + 4 + 4 + 8 + 8 * n + 24 + 4 + 4 + 4 + 4);
        assert_eq!(Command::SIZE, 3 * 8 + 3 * 24 + 8 + 4 + 4);
    }

    #[test]
    fn frames_round_trip_back_to_back() {
        let pose = HandPose {
            seq: 42,
            stamp_ns: 7,
            position: [0.1, -0.2, 0.3],
            ..HandPose::default()
        };
        let cmd = Command {
            seq: 43,
            alpha: 0.5,
            goal_id: 9,
            ..Command::default()
        };
        let mut bytes = Vec::new();
        write_frame(&mut bytes, &pose).unwrap();
        write_frame(&mut bytes, &cmd).unwrap();
        let mut r = bytes.as_slice();
        assert_eq!(read_frame::<HandPose>(&mut r).unwrap(), Some(pose));
        assert_eq!(read_frame::<Command>(&mut r).unwrap(), Some(cmd));
        assert_eq!(read_frame::<Command>(&mut r).unwrap(), None);
    }

    /// A reader that hands out one byte per call, like a stream split into segments.
    struct Trickle<'a>(&'a [u8]);
    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            if self.0.is_empty() || buf.is_empty() {
                return Ok(0);
            }
            buf[0] = self.0[0];
            self.0 = &self.0[1..];
            Ok(1)
        }
    }

    #[test]
    fn split_frames_are_reassembled_and_truncation_is_an_error() {
        let intent = Intent {
            seq: 5,
            confidence: 0.25,
            ..Intent::default()
        };
        let bytes = as_bytes(&intent).to_vec();
        assert_eq!(
            read_frame::<Intent>(&mut Trickle(&bytes)).unwrap(),
            Some(intent)
        );
        let err = read_frame::<Intent>(&mut Trickle(&bytes[..100])).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::UnexpectedEof);
        assert!(err.to_string().contains("100 of"), "{err}");
    }
}
