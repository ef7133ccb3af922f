//! The AppTick's clock: a kernel timer (Linux's timerfd) that the runtime's epoll waits on, so
//! each tick costs one wake-up. tokio's timer wheel holds a deadline more than 64 ms away in
//! 64 ms slots: a 10 Hz tick on it woke the thread twice (at the slot, then at the tick), and
//! re-arming it each tick wrote the driver's eventfd for a third pass through epoll. Where a
//! timerfd cannot be made (another system, no file descriptors), tokio's interval.
//!
//! The first tick is at once, as tokio's. A tick missed because the app was busy is not made
//! up: the next comes at the next multiple of the period, so the ticks keep their phase.

use std::time::Duration;

/// Ticks every `period`, from now.
pub(crate) struct AppTicker {
    clock: Clock,
    period: Duration,
}

enum Clock {
    #[cfg(target_os = "linux")]
    Kernel(tokio::io::unix::AsyncFd<Timer>),
    Wheel(tokio::time::Interval),
}

impl AppTicker {
    /// A ticker of `period` (at least 1 µs); the first tick is due at once.
    pub(crate) fn new(period: Duration) -> AppTicker {
        let period = period.max(Duration::from_micros(1));
        #[cfg(target_os = "linux")]
        match kernel_timer(period) {
            Ok(fd) => {
                return AppTicker {
                    clock: Clock::Kernel(fd),
                    period,
                };
            }
            Err(e) => tracing::warn!("no kernel timer for the AppTick ({e}): using tokio's"),
        }
        AppTicker {
            clock: Clock::Wheel(wheel(period)),
            period,
        }
    }

    /// Waits for the next tick. Cancel-safe: a tick is taken only by the call that returns it.
    pub(crate) async fn tick(&mut self) {
        match &mut self.clock {
            #[cfg(target_os = "linux")]
            Clock::Kernel(fd) => loop {
                let Ok(mut ready) = fd.readable().await else {
                    break;
                };
                // the timer's count of expirations since the last read: one tick however
                // many (a busy app is not handed a burst)
                match ready.try_io(|fd| fd.get_ref().0.wait().map_err(std::io::Error::from)) {
                    Ok(Ok(())) => return,
                    Ok(Err(e)) => {
                        tracing::warn!("the AppTick's kernel timer failed ({e}): using tokio's");
                        break;
                    }
                    Err(_would_block) => continue,
                }
            },
            Clock::Wheel(interval) => {
                interval.tick().await;
                return;
            }
        }
        // The kernel timer failed: the wheel from here on, its first tick at once.
        #[cfg(target_os = "linux")]
        {
            let mut interval = wheel(self.period);
            interval.tick().await;
            self.clock = Clock::Wheel(interval);
        }
    }
}

/// The timerfd as tokio's `AsyncFd` takes it.
#[cfg(target_os = "linux")]
struct Timer(nix::sys::timerfd::TimerFd);

#[cfg(target_os = "linux")]
impl std::os::fd::AsRawFd for Timer {
    fn as_raw_fd(&self) -> std::os::fd::RawFd {
        use std::os::fd::AsFd;
        self.0.as_fd().as_raw_fd()
    }
}

fn wheel(period: Duration) -> tokio::time::Interval {
    let mut i = tokio::time::interval(period);
    i.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    i
}

#[cfg(target_os = "linux")]
fn kernel_timer(period: Duration) -> std::io::Result<tokio::io::unix::AsyncFd<Timer>> {
    use nix::sys::time::TimeSpec;
    use nix::sys::timerfd::{ClockId, Expiration, TimerFd, TimerFlags, TimerSetTimeFlags};
    let fd = TimerFd::new(
        ClockId::CLOCK_MONOTONIC,
        TimerFlags::TFD_NONBLOCK | TimerFlags::TFD_CLOEXEC,
    )?;
    // a zero first expiry would disarm it: the first tick 1 ns from now, then every period
    fd.set(
        Expiration::IntervalDelayed(
            TimeSpec::from_duration(Duration::from_nanos(1)),
            TimeSpec::from_duration(period),
        ),
        TimerSetTimeFlags::empty(),
    )?;
    // `with_interest` is deprecated for a file descriptor the AsyncFd might outlive; its
    // replacement is `unsafe` (this crate forbids it) and asks only what holds here: Timer owns
    // the timerfd, so the descriptor stays open, and the same, for the AsyncFd's whole life.
    #[allow(deprecated)]
    tokio::io::unix::AsyncFd::with_interest(Timer(fd), tokio::io::Interest::READABLE)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// At 50 ms: the first tick at once, then ten more at the period, none early and, on an
    /// idle test thread, none far late.
    #[tokio::test(flavor = "current_thread")]
    async fn ticks_at_its_period_from_at_once() {
        let mut t = AppTicker::new(Duration::from_millis(50));
        #[cfg(target_os = "linux")]
        assert!(
            matches!(t.clock, Clock::Kernel(_)),
            "a kernel timer on Linux"
        );
        let start = Instant::now();
        t.tick().await;
        assert!(
            start.elapsed() < Duration::from_millis(40),
            "{:?}",
            start.elapsed()
        );
        for n in 1..=10u32 {
            t.tick().await;
            let at = start.elapsed();
            assert!(
                at >= Duration::from_millis(50) * n - Duration::from_millis(1),
                "tick {n} at {at:?}"
            );
        }
        assert!(
            start.elapsed() < Duration::from_millis(2000),
            "{:?}",
            start.elapsed()
        );
    }

    /// A tick not waited for while the app is busy is not made up with a burst: after a busy
    /// spell of five periods the next tick is one, and the one after it a period later.
    #[tokio::test(flavor = "current_thread")]
    async fn a_busy_spell_is_not_made_up() {
        let mut t = AppTicker::new(Duration::from_millis(100));
        t.tick().await;
        // busy until 530 ms: the next tick due is the one at 600 ms
        std::thread::sleep(Duration::from_millis(530));
        t.tick().await; // the missed ones, taken as one
        let after = Instant::now();
        t.tick().await;
        assert!(
            after.elapsed() >= Duration::from_millis(20),
            "the tick after a busy spell came at once: {:?}",
            after.elapsed()
        );
    }

    /// Dropped in the middle of a wait (as `select!` drops it), the tick is not lost.
    #[tokio::test(flavor = "current_thread")]
    async fn a_cancelled_wait_loses_no_tick() {
        let mut t = AppTicker::new(Duration::from_millis(30));
        t.tick().await;
        let none = tokio::time::timeout(Duration::from_millis(5), t.tick()).await;
        assert!(none.is_err(), "a tick 5 ms after the first");
        let start = Instant::now();
        t.tick().await;
        assert!(start.elapsed() < Duration::from_millis(1000));
    }
}
