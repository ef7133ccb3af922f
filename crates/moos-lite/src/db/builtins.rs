//! The built-in variables of PROTOCOL.md §8, refreshed only from packet processing.

use bytes::Bytes;

use crate::db::Db;
use crate::db::format::{push_padded, summary_value, time_of_day};
use crate::wire::Value;

/// Seconds between refreshes; the check runs while the DB handles a client packet.
pub const BUILTIN_PERIOD: f64 = 2.0;

impl Db {
    /// `CMOOSDB::OnRxPkt`: more than 2 s since the last refresh publishes, in this order,
    /// DB_TIME, DB_UPTIME, DB_CLIENTS, DB_VARSUMMARY, DB_QOS and DB_RWSUMMARY.
    pub(super) fn refresh_builtins(&mut self, now: f64) {
        if now - self.summary_time <= BUILTIN_PERIOD {
            return;
        }
        self.summary_time = now;
        self.publish(b"DB_TIME", Value::Double(now), now);
        self.publish(b"DB_UPTIME", Value::Double(now - self.start_time), now);
        let clients = self.db_clients();
        self.publish(b"DB_CLIENTS", Value::String(clients), now);
        let summary = self.var_summary();
        self.publish(b"DB_VARSUMMARY", Value::String(summary), now);
        let qos = self.qos_summary();
        self.publish(b"DB_QOS", Value::String(qos), now);
        let rw = self.rw_summary();
        self.publish(b"DB_RWSUMMARY", Value::String(rw), now);
    }

    /// DB_CLIENTS: every name followed by a comma (`a,b,`).
    pub fn db_clients(&self) -> Bytes {
        let mut s = Vec::new();
        for n in self.client_names() {
            s.extend_from_slice(n);
            s.push(b',');
        }
        s.into()
    }

    /// DB_VARSUMMARY: one `\n`-terminated line per variable (name, write time, writer, frequency,
    /// type, value), columns padded to 20 as `CMOOSDB::UpdateSummaryVar` does.
    pub fn var_summary(&self) -> Bytes {
        let mut s = Vec::with_capacity(self.vars.len() * 96);
        for v in self.vars.values() {
            push_padded(&mut s, &v.name, 20);
            s.push(b' ');
            push_padded(&mut s, time_of_day(v.written_time).as_bytes(), 20);
            s.push(b' ');
            if v.writer().is_empty() {
                push_padded(&mut s, b"(write pending)", 20);
            } else {
                push_padded(&mut s, v.writer(), 20);
            }
            s.push(b' ');
            push_padded(&mut s, format!("{:.1}", v.write_freq).as_bytes(), 4);
            s.extend_from_slice(b"Hz ");
            push_padded(&mut s, &[v.data_type.0], 2);
            s.push(b' ');
            s.extend_from_slice(&summary_value(v.data_type.0, v.dval, v.sval()));
            s.push(b'\n');
        }
        s.into()
    }

    /// DB_QOS: `<name>=<recent>:<max>:<min>:<avg>,` per client in name order (latency in ms).
    pub fn qos_summary(&self) -> Bytes {
        let mut names: Vec<&Bytes> = self.clients.names_newest_first().collect();
        names.sort();
        let mut s = Vec::new();
        for n in names {
            s.extend_from_slice(n);
            s.push(b'=');
            if let Some(c) = self.clients.get(n) {
                s.extend_from_slice(c.qos.summary().as_bytes());
            }
            s.push(b',');
        }
        s.into()
    }

    /// DB_RWSUMMARY: `<client>=<subscribed vars>&<published vars>` (each `:`-separated), joined by `,`.
    pub fn rw_summary(&self) -> Bytes {
        let mut parts: Vec<Vec<u8>> = Vec::new();
        for n in self.client_names() {
            let mut p = n.to_vec();
            p.push(b'=');
            let subs: Vec<&[u8]> = self
                .vars
                .values()
                .filter(|v| v.subscribers.contains_key(n))
                .map(|v| &v.name[..])
                .collect();
            p.extend_from_slice(&subs.join(&b':'));
            p.push(b'&');
            let pubs: Vec<&[u8]> = self
                .vars
                .values()
                .filter(|v| v.writers.contains(n))
                .map(|v| &v.name[..])
                .collect();
            p.extend_from_slice(&pubs.join(&b':'));
            parts.push(p);
        }
        parts.join(&b',').into()
    }
}
