//! Large per-call arrays asked to be backed by transparent huge pages (Linux `MADV_HUGEPAGE`), so that their first touch costs a few 2 MiB page faults instead of thousands of 4 KiB ones.
//!
//! A 1M-triangle mesh's tangent generation touches about 60 MB of fresh arrays. Where the
//! allocator hands out new mappings (a one-shot import, or any array past glibc's mmap
//! threshold), each 4 KiB page faults on first touch; on the 2-core VM of docs/tangents.md that
//! cost more than the arithmetic, and two threads faulting at once were slower than one. With
//! `MADV_HUGEPAGE` (honoured when `/sys/kernel/mm/transparent_hugepage/enabled` is `madvise` or
//! `always`) the kernel maps 2 MiB pages instead. Elsewhere, or where the memory is already
//! mapped (reused by the allocator), the advice changes nothing. It never changes contents.
//!
//! Copies of such arrays ([`copy_checked`]) can also be streamed past the caches, and run a check
//! on each piece as it is copied, so validating a mesh and copying it read it once.

/// Arrays smaller than this are left alone (no 2 MiB page would fit inside them usefully).
const MIN_BYTES: usize = 4 << 20;

/// Asks for huge pages on the 2 MiB-aligned part of `v`'s allocation (its whole capacity).
fn advise<T>(v: &mut Vec<T>) {
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if bytes < MIN_BYTES {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_mut_ptr() as usize;
        let (begin, end) = (start.next_multiple_of(HUGE), (start + bytes) & !(HUGE - 1));
        if end > begin {
            // SAFETY: [begin, end) lies inside the allocation; MADV_HUGEPAGE is advice about
            // how to back the range and never changes its contents. A failure (EINVAL where THP
            // is not built in) leaves the range as it was, which is fine.
            unsafe {
                libc::madvise(begin as *mut libc::c_void, end - begin, libc::MADV_HUGEPAGE);
            }
        }
    }
}

/// Copies `src` into `out` (of the same length). With `stream`, on x86_64 with AVX, pieces of at
/// least 4 KiB are written with non-temporal (streaming) stores: a copy far larger than the
/// caches would otherwise read every destination line from memory before overwriting it, a
/// third more traffic.
pub(crate) fn copy_piece<T: Copy>(out: &mut [std::mem::MaybeUninit<T>], src: &[T], stream: bool) {
    debug_assert_eq!(out.len(), src.len());
    let bytes = std::mem::size_of_val(src);
    #[cfg(target_arch = "x86_64")]
    if stream && bytes >= 4096 && std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX was detected; `out` and `src` are `bytes` long and do not overlap.
        unsafe { stream_copy(out.as_mut_ptr() as *mut u8, src.as_ptr() as *const u8, bytes) };
        return;
    }
    for (o, &s) in out.iter_mut().zip(src) {
        o.write(s);
    }
}

/// `bytes` from `src` to `dst`: the unaligned head and tail plainly, the 32-byte aligned middle
/// with streaming stores, then a store fence (so the data is ordered before whatever publishes
/// it to other threads).
///
/// # Safety
/// AVX is available; `src` and `dst` are valid for `bytes` and do not overlap.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn stream_copy(dst: *mut u8, src: *const u8, bytes: usize) {
    use std::arch::x86_64::*;
    let head = (dst as usize).next_multiple_of(32) - dst as usize;
    let body = (bytes - head) / 32 * 32;
    // SAFETY: every range below lies inside `bytes` (the contract).
    unsafe {
        std::ptr::copy_nonoverlapping(src, dst, head);
        let (mut d, mut s) = (dst.add(head), src.add(head));
        for _ in 0..body / 32 {
            _mm256_stream_si256(d as *mut __m256i, _mm256_loadu_si256(s as *const __m256i));
            (d, s) = (d.add(32), s.add(32));
        }
        std::ptr::copy_nonoverlapping(s, d, bytes - head - body);
        _mm_sfence();
    }
}

/// `Vec::with_capacity(n)`, with huge pages asked for.
pub(crate) fn with_capacity<T>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise(&mut v);
    v
}

/// Copies of more bytes than this in all (a mesh's arrays together) are better streamed past the
/// caches (see [`copy_piece`]): at 1M triangles (28 MB) streaming saved 2-3% of the generation,
/// at 100k (2.8 MB, which the caches hold for the pass that reads the copy) it cost 3-5%.
pub(crate) const STREAM_BYTES: usize = 16 << 20;

/// `src.to_vec()`, with huge pages asked for, copied by rayon when `parallel` and with
/// streaming stores when `stream`, and with `check` run on each piece of `piece` elements of
/// `src` just after the piece is copied, while it is in cache (so a check costs no second read
/// from memory): the copy, and the pieces' results in order.
pub(crate) fn copy_checked<T: Copy + Send + Sync, R: Send>(
    src: &[T],
    parallel: bool,
    stream: bool,
    piece: usize,
    check: impl Fn(&[T]) -> R + Sync,
) -> (Vec<T>, Vec<R>) {
    use rayon::prelude::*;
    let mut v = with_capacity(src.len());
    let spare = &mut v.spare_capacity_mut()[..src.len()];
    let fill = |(out, src): (&mut [std::mem::MaybeUninit<T>], &[T])| {
        copy_piece(out, src, stream);
        check(src)
    };
    let results = if parallel {
        spare
            .par_chunks_mut(piece)
            .zip(src.par_chunks(piece))
            .map(fill)
            .collect()
    } else {
        spare.chunks_mut(piece).zip(src.chunks(piece)).map(fill).collect()
    };
    // SAFETY: all src.len() elements were written just above.
    unsafe { v.set_len(src.len()) };
    (v, results)
}

#[cfg(test)]
mod tests {
    /// Sizes below, at and past the advice threshold, in parallel and not, including lengths
    /// that are not a multiple of the parallel chunk, pieces streamed and not; the checked copy
    /// returns each piece's result in order.
    #[test]
    fn arrays_hold_what_vec_would() {
        for n in [0, 1, 1000, (4 << 20) / 48 + 12_345, 3 << 20] {
            for parallel in [false, true] {
                let src: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect();
                // Pieces below and above the 4 KiB of the streaming copy, streamed and not.
                for (piece, stream) in [(1000, true), (1500, true), (1 << 16, true), (1500, false)] {
                    let sum = |p: &[u32]| p.iter().map(|&x| x as u64).sum::<u64>();
                    let (copy, sums) = super::copy_checked(&src, parallel, stream, piece, sum);
                    assert_eq!(copy, src, "n {n}, piece {piece}");
                    let expected: Vec<u64> = src.chunks(piece).map(sum).collect();
                    assert_eq!(sums, expected, "n {n}, piece {piece}");
                }
                assert!(super::with_capacity::<u8>(n).capacity() >= n);
            }
        }
    }
}
