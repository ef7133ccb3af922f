//! SERVER_REQUEST (`CMOOSDB::DoServerRequest`), PROTOCOL.md §7: `ALL`, `PROC_SUMMARY`,
//! `VAR_SUMMARY`, `DB_CLEAR`. Replies carry the request's id (-2) and are pushed to the *front* of
//! the reply list, so later replies come first.

use std::collections::VecDeque;

use bytes::Bytes;

use crate::db::{Db, Mail};
use crate::wire::{DataType, Message, MsgType};

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

impl Db {
    pub(super) fn server_request(&mut self, req: &Message, tx: &mut VecDeque<Mail>, now: f64) {
        let key = &req.key[..];
        if key == b"ALL" {
            self.all_request(req.id, tx);
        } else if contains(key, b"PROC_SUMMARY") {
            self.proc_summary_request(req.id, tx, now);
        } else if contains(key, b"VAR_SUMMARY") {
            self.var_summary_request(req.id, tx, now);
        } else if contains(key, b"DB_CLEAR") {
            self.clear(now);
        }
    }

    /// `ALL`: one NOTIFY per variable; time = write time minus DB start (or -1), dval2 = frequency.
    fn all_request(&self, id: i32, tx: &mut VecDeque<Mail>) {
        for v in self.vars.values() {
            let mut m = Message::new(MsgType::NOTIFY, v.name.clone());
            m.id = id;
            m.data_type = v.data_type;
            m.time = v.written_time - self.start_time;
            if m.time < 0.0 {
                m.time = -1.0;
            }
            m.src = Bytes::copy_from_slice(v.writer());
            m.src_aux = Bytes::copy_from_slice(v.src_aux());
            m.sval = Bytes::copy_from_slice(v.sval());
            m.dval = v.dval;
            m.dval2 = v.write_freq;
            m.community = Bytes::copy_from_slice(v.community());
            tx.push_front(Mail::new(&m));
        }
    }

    /// `PROC_SUMMARY`: per client `<name>:SUBSCRIBED=,<v>..,PUBLISHED=,<v>..`.
    fn proc_summary_request(&self, id: i32, tx: &mut VecDeque<Mail>, now: f64) {
        for who in self.client_names() {
            let mut subscribed = b"SUBSCRIBED=".to_vec();
            let mut published = b"PUBLISHED=".to_vec();
            for v in self.vars.values() {
                if v.writers.contains(who) {
                    published.push(b',');
                    published.extend_from_slice(&v.name);
                }
                if v.subscribers.contains_key(who) {
                    subscribed.push(b',');
                    subscribed.extend_from_slice(&v.name);
                }
            }
            let mut sval = who.to_vec();
            sval.push(b':');
            sval.extend_from_slice(&subscribed);
            sval.push(b',');
            sval.extend_from_slice(&published);
            let mut m = Message::new(MsgType::NOTIFY, Bytes::from_static(b"PROC_SUMMARY"));
            m.id = id;
            m.data_type = DataType::STRING;
            m.time = now - self.start_time;
            m.src = self.name.clone();
            m.sval = sval.into();
            tx.push_front(Mail::new(&m));
        }
    }

    /// `VAR_SUMMARY`: every variable name, comma-separated.
    fn var_summary_request(&self, id: i32, tx: &mut VecDeque<Mail>, now: f64) {
        let names: Vec<&[u8]> = self.vars.keys().map(|k| &k[..]).collect();
        let mut m = Message::new(MsgType::NOTIFY, Bytes::from_static(b"VAR_SUMMARY"));
        m.id = id;
        m.data_type = DataType::STRING;
        m.time = now;
        m.src = self.name.clone();
        m.sval = names.join(&b',').into();
        tx.push_front(Mail::new(&m));
    }

    /// `DB_CLEAR`: every variable back to never written, every mailbox emptied, uptime restarted.
    fn clear(&mut self, now: f64) {
        for v in self.vars.values_mut() {
            v.reset();
        }
        for slot in 0..self.clients.slots.len() {
            self.clients.clear_mailbox(slot);
        }
        self.start_time = now;
        tracing::info!("DB_CLEAR: variables reset and mail queues emptied");
    }
}
