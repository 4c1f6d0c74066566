//! Work spread over a number of threads the user chose (`--jobs`), with the
//! results in the input's order, so that nothing made from them depends on
//! how many threads made it.

/// `f` of each item, in the items' order, on `jobs` threads (a rayon pool of
/// its own); one job, or a pool that cannot start (no threads to be had),
/// maps on this thread.
pub(crate) fn map_in_order<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    use rayon::prelude::*;
    let pool = (jobs > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(jobs)
                .build()
                .ok()
        })
        .flatten();
    match pool {
        Some(pool) => pool.install(|| items.par_iter().map(&f).collect()),
        None => items.iter().map(&f).collect(),
    }
}
