//! Large per-call arrays asked to be backed by transparent huge pages (Linux `MADV_HUGEPAGE`), so that their first touch costs a few 2 MiB page faults instead of thousands of 4 KiB ones.
//!
//! A 1M-triangle mesh's tangent generation touches about 60 MB of fresh arrays. Where the
//! allocator hands out new mappings (a one-shot import, or any array past glibc's mmap
//! threshold), each 4 KiB page faults on first touch; on the 2-core VM of docs/tangents.md that
//! cost more than the arithmetic, and two threads faulting at once were slower than one. With
//! `MADV_HUGEPAGE` (honoured when `/sys/kernel/mm/transparent_hugepage/enabled` is `madvise` or
//! `always`) the kernel maps 2 MiB pages instead. Elsewhere, or where the memory is already
//! mapped (reused by the allocator), the advice changes nothing. It never changes contents.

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

/// `Vec::with_capacity(n)`, with huge pages asked for.
pub(crate) fn with_capacity<T>(n: usize) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise(&mut v);
    v
}

/// `src.to_vec()`, with huge pages asked for, copied by rayon when `parallel`.
pub(crate) fn copy<T: Copy + Send + Sync>(src: &[T], parallel: bool) -> Vec<T> {
    copy_checked(src, parallel, 1 << 16, |_| ()).0
}

/// [`copy`], with `check` run on each piece of `piece` elements of `src` just after the piece
/// is copied, while it is in cache (so a check costs no second read from memory): the copy,
/// and the pieces' results in order.
pub(crate) fn copy_checked<T: Copy + Send + Sync, R: Send>(
    src: &[T],
    parallel: bool,
    piece: usize,
    check: impl Fn(&[T]) -> R + Sync,
) -> (Vec<T>, Vec<R>) {
    use rayon::prelude::*;
    let mut v = with_capacity(src.len());
    let spare = &mut v.spare_capacity_mut()[..src.len()];
    let fill = |(out, src): (&mut [std::mem::MaybeUninit<T>], &[T])| {
        for (o, &s) in out.iter_mut().zip(src) {
            o.write(s);
        }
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
    /// that are not a multiple of the parallel chunk; the checked copy returns each piece's
    /// result in order.
    #[test]
    fn arrays_hold_what_vec_would() {
        for n in [0, 1, 1000, (4 << 20) / 48 + 12_345, 3 << 20] {
            for parallel in [false, true] {
                let src: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2_654_435_761)).collect();
                assert_eq!(super::copy(&src, parallel), src, "n {n}");
                let (copy, sums) =
                    super::copy_checked(&src, parallel, 1000, |p| p.iter().map(|&x| x as u64).sum::<u64>());
                assert_eq!(copy, src, "n {n}");
                let expected: Vec<u64> = src.chunks(1000).map(|p| p.iter().map(|&x| x as u64).sum()).collect();
                assert_eq!(sums, expected, "n {n}");
                assert!(super::with_capacity::<u8>(n).capacity() >= n);
            }
        }
    }
}
