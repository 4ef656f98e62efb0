//! The real-time lip-sync allocates nothing per pushed block once warmed up (issue 15): a
//! counting global allocator around `LiveLipSync::push` and `poll`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use lpvox::lipsync::{LiveConfig, LiveLipSync, ReferenceSet};

/// The system allocator, counting allocations (and reallocations) while `COUNTING` is set.
struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Speech-like input: a vowel-ish buzz with a moving pitch, bursts of noise and pauses, so
/// every stage (voicing, F0 runs, the silence gate, shape changes) is exercised.
fn signal(seconds: f64) -> Vec<f32> {
    let rate = 16_000.0;
    let mut phase = 0.0f64;
    let (mut y1, mut y2) = (0.0f64, 0.0f64);
    let mut seed = 1u64;
    (0..(seconds * rate) as usize)
        .map(|i| {
            let t = i as f64 / rate;
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = ((seed >> 33) as f64 / (1u64 << 31) as f64) - 1.0;
            let f0 = 120.0 + 30.0 * (t * 2.1).sin();
            phase += f0 / rate;
            let pulse = if phase >= 1.0 {
                phase -= 1.0;
                1.0
            } else {
                0.0
            };
            let x = match ((t * 4.0) as usize) % 5 {
                0..=2 => pulse,
                3 => 0.2 * noise,
                _ => 0.0,
            };
            let y = x + 1.5 * y1 - 0.8 * y2;
            y2 = y1;
            y1 = y;
            (0.05 * y) as f32
        })
        .collect()
}

#[test]
fn no_allocation_per_pushed_block_after_warm_up() {
    let refs = ReferenceSet::builtin();
    for (lookahead_ms, block) in [(80.0, 160usize), (0.0, 160), (200.0, 441), (80.0, 1)] {
        let mut live = LiveLipSync::new(
            refs,
            LiveConfig {
                lookahead_ms,
                ..LiveConfig::default()
            },
        )
        .unwrap();
        let x = signal(8.0);
        let warm_up = 16_000 * 2;
        let mut frames = 0usize;
        let mut counted_blocks = 0usize;
        for (i, b) in x.chunks(block).enumerate() {
            let counting = i * block >= warm_up;
            COUNTING.store(counting, Ordering::Relaxed);
            live.push(b).unwrap();
            while let Some(f) = live.poll() {
                frames += usize::from(counting);
                std::hint::black_box(f);
            }
            COUNTING.store(false, Ordering::Relaxed);
            counted_blocks += usize::from(counting);
        }
        let allocations = ALLOCATIONS.swap(0, Ordering::Relaxed);
        // 6 s of audio after the warm-up: about 180 animation frames were made and polled.
        assert!(frames > 170, "{frames} frames");
        assert!(counted_blocks > 90, "{counted_blocks} blocks");
        assert_eq!(
            allocations, 0,
            "{allocations} allocations in {counted_blocks} blocks of {block} samples \
             ({lookahead_ms} ms look-ahead)"
        );
        live.finish().unwrap();
    }
}
