//! Counting log events of a library by what they say: for an app whose library reports a
//! condition only in its log (the Foxglove SDK's "outbox full"), a counter the app can show in
//! its AppCast. The app runtime's log subscriber carries [`CountLayer`]; [`watch`] adds a
//! counter. With no counter registered an event costs one atomic load.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context, Layer};

struct Watch {
    target_prefix: String,
    contains: String,
    count: Arc<AtomicU64>,
}

static WATCHES: Mutex<Vec<Watch>> = Mutex::new(Vec::new());
static ANY: AtomicBool = AtomicBool::new(false);

/// A counter of the log events whose target starts with `target_prefix` and whose message
/// contains `contains`.
pub fn watch(target_prefix: &str, contains: &str) -> Arc<AtomicU64> {
    let count = Arc::new(AtomicU64::new(0));
    let mut w = WATCHES.lock().unwrap_or_else(|e| e.into_inner());
    w.push(Watch {
        target_prefix: target_prefix.to_string(),
        contains: contains.to_string(),
        count: count.clone(),
    });
    ANY.store(true, Ordering::Release);
    count
}

struct Message(String);

impl Visit for Message {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0.push_str(value);
        }
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

/// The layer that feeds the counters.
pub struct CountLayer;

impl<S: tracing::Subscriber> Layer<S> for CountLayer {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        if !ANY.load(Ordering::Acquire) {
            return;
        }
        let target = event.metadata().target();
        let w = WATCHES.lock().unwrap_or_else(|e| e.into_inner());
        if !w.iter().any(|w| target.starts_with(&w.target_prefix)) {
            return;
        }
        let mut m = Message(String::new());
        event.record(&mut m);
        for w in w.iter() {
            if target.starts_with(&w.target_prefix) && m.0.contains(&w.contains) {
                w.count.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use tracing_subscriber::layer::SubscriberExt;

    #[test]
    fn counts_matching_events_only() {
        let n = super::watch(module_path!(), "outbox for client");
        let sub = tracing_subscriber::registry().with(super::CountLayer);
        tracing::subscriber::with_default(sub, || {
            tracing::info!("outbox for client 127.0.0.1:5 full");
            tracing::info!("something else");
            tracing::info!(target: "elsewhere", "outbox for client 1 full");
        });
        assert_eq!(n.load(std::sync::atomic::Ordering::Relaxed), 1);
    }
}
