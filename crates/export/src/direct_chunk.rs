//! HDF5's direct chunk write (`H5Dwrite_chunk`, libhdf5 ≥ 1.10.3): the camera frames arrive
//! already deflated from the reader threads, and the single writer stores each one as a chunk of
//! a normal deflate-filtered dataset, skipping the filter pipeline. hdf5-metno 0.15 has no safe
//! wrapper for it, so this is the crate's one `unsafe` call (the crate's `[lints]` deny
//! `unsafe_code` instead of forbidding it for this module alone).
#![allow(unsafe_code)]

use hdf5::Dataset;
use hdf5_sys::h5::hsize_t;
use hdf5_sys::h5d::H5Dwrite_chunk;
use hdf5_sys::h5p::H5P_DEFAULT;

/// Filter mask of a chunk that went through every filter of the dataset's pipeline (a set bit
/// would mark a filter as skipped).
const ALL_FILTERS_APPLIED: u32 = 0;

/// Stores `bytes` as the chunk of `dataset` whose first element is `offset`. `bytes` must be the
/// chunk exactly as the dataset's filter pipeline would have written it (for a deflate-only
/// dataset: one zlib stream of a whole chunk); libhdf5 does not check it, reading does.
pub(crate) fn write_chunk(dataset: &Dataset, offset: &[hsize_t], bytes: &[u8]) -> hdf5::Result<()> {
    if offset.len() != dataset.ndim() {
        return Err(format!(
            "chunk offset of rank {} for a dataset of rank {}",
            offset.len(),
            dataset.ndim()
        )
        .into());
    }
    // hdf5-metno's library lock: libhdf5 is not thread-safe, every call goes through it.
    hdf5::sync::sync(|| {
        // SAFETY: `dataset.id()` is a live dataset id (borrowed for the call), `offset` holds
        // exactly `rank` coordinates (checked above), and `bytes` is valid for `bytes.len()`
        // bytes; libhdf5 only reads both buffers and copies the chunk into the file.
        let status = unsafe {
            H5Dwrite_chunk(
                dataset.id(),
                H5P_DEFAULT,
                ALL_FILTERS_APPLIED,
                offset.as_ptr(),
                bytes.len(),
                bytes.as_ptr().cast(),
            )
        };
        hdf5::h5check(status).map(drop)
    })
}
