//! The simulator on its own thread, its samples handed over chunk by chunk
//! to the consumer (the navigator) as an iterator.

use super::{simulate, Truth};
use crate::imu::UnitSpec;
use crate::io::ImuSample;
use crate::plan::Plan;

/// The samples of [`with_stream`] as they arrive from the simulator's
/// thread, chunk by chunk. A concrete iterator (not a `dyn Iterator`), so
/// that the consumer's per-sample loop (the navigator) inlines `next`.
/// A chunk read to the end goes back to the simulator to be filled again.
pub struct SampleStream {
    rx: std::sync::mpsc::Receiver<Vec<ImuSample>>,
    back: std::sync::mpsc::Sender<Vec<ImuSample>>,
    chunk: Vec<ImuSample>,
    /// The next sample of `chunk`.
    pos: usize,
}

impl Iterator for SampleStream {
    type Item = Result<ImuSample, crate::io::LogError>;

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        if self.pos == self.chunk.len() && !self.refill() {
            return None;
        }
        let s = *self.chunk.get(self.pos)?;
        self.pos += 1;
        Some(Ok(s))
    }
}

impl SampleStream {
    /// The next chunk in place of the one read to the end (once a chunk,
    /// out of the consumer's per-sample loop); false when the simulation
    /// is done.
    #[cold]
    #[inline(never)]
    fn refill(&mut self) -> bool {
        loop {
            // The sender is dropped when the simulation is done.
            let Ok(next) = self.rx.recv() else {
                return false;
            };
            let mut done = std::mem::replace(&mut self.chunk, next);
            self.pos = 0;
            done.clear();
            // The simulator may be done and gone: then the chunk is freed.
            let _ = self.back.send(done);
            if !self.chunk.is_empty() {
                return true;
            }
        }
    }
}

/// Runs the simulator in a second thread and hands the samples to `consume`
/// as an iterator (bounded memory, both cores busy). Sample order and values
/// are those of [`simulate`]; the samples follow [`timed_plan`](super::timed_plan).
pub fn with_stream<R: Send>(
    plan: &Plan,
    unit: &UnitSpec,
    truth: &Truth,
    seed: u64,
    consume: impl FnOnce(&mut SampleStream) -> R + Send,
) -> R {
    // 4096 samples (256 KiB) a chunk, 4 in flight. The chunks are used
    // again (the consumer sends them back), so a chunk is allocated once,
    // not a fresh mapping whose pages fault in one by one (malloc maps
    // blocks above 128 KiB by default). The simulator is faster than the
    // navigator and waits for room in the channel: once a chunk, so the
    // larger the chunk the fewer the wake-ups (1024-sample chunks woke it
    // 21 000 times a run of the default study).
    const CHUNK: usize = 4096;
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<ImuSample>>(4);
        let (back, used) = std::sync::mpsc::channel::<Vec<ImuSample>>();
        let producer = scope.spawn(move || {
            let mut buf = Vec::with_capacity(CHUNK);
            let run = simulate(plan, unit, truth, seed, |s| {
                buf.push(*s);
                if buf.len() == CHUNK {
                    let mut next = used.try_recv().unwrap_or_default();
                    next.reserve(CHUNK);
                    let full = std::mem::replace(&mut buf, next);
                    // A closed receiver means the consumer stopped early.
                    tx.send(full).map_err(|_| ())?;
                }
                Ok::<(), ()>(())
            });
            if !buf.is_empty() {
                let _ = tx.send(buf);
            }
            run
        });
        let mut it = SampleStream {
            rx,
            back,
            chunk: Vec::new(),
            pos: 0,
        };
        let result = consume(&mut it);
        drop(it);
        // Err only when the consumer stopped early; the samples are not needed.
        let _ = producer.join().expect("simulator thread");
        result
    })
}
