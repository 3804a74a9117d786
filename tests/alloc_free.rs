//! The hot loop allocates nothing: World::step and Observer::observe_all, counted by a
//! global allocator that tallies every allocation made on this thread's watch.

use dtzoo::env::bench::{BenchSpec, instance, record_actions};
use dtzoo::env::{Observations, Observer, OnTarget, StepEvent, World};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Each test watches and counts its own thread: the harness and the other tests
    /// allocate on theirs.
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if WATCHING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_and_observing_do_not_allocate() {
    for on_target in [OnTarget::Nothing, OnTarget::Finish] {
        let spec = BenchSpec {
            agents: 64,
            ..BenchSpec::default()
        };
        let inst = instance(&spec).unwrap();
        let actions = record_actions(&inst, 500, 1);
        let mut world = World::new(&inst, on_target);
        let mut observer = Observer::new(inst.grid(), 10).unwrap();
        let mut obs = Observations::new(64, 10);
        let mut events = vec![StepEvent::default(); 64];
        // One warm-up step lets the observer size its scratch lists once.
        observer.observe_all(&world, &mut obs);
        WATCHING.set(true);
        for joint in actions.chunks_exact(64) {
            if world.step(joint, &mut events).unwrap() {
                world.reset();
            }
            observer.observe_all(&world, &mut obs);
        }
        WATCHING.set(false);
        let counted = ALLOCATIONS.replace(0);
        assert_eq!(counted, 0, "{on_target}: allocations in the hot loop");
    }
}

#[test]
fn the_counter_sees_allocations() {
    let before = ALLOCATIONS.get();
    WATCHING.set(true);
    let v: Vec<u64> = std::hint::black_box(vec![1, 2, 3]);
    WATCHING.set(false);
    assert_eq!(v.len(), 3);
    assert!(ALLOCATIONS.get() > before, "a vec! must be counted");
}
