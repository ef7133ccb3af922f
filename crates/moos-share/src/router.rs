//! The routing table: which (destination name, address) pairs a message goes to now.
//!
//! Rules, as the reference applies them:
//! - a key with exact routes is sent on those only; wildcard routes are tried for the others;
//! - a wildcard route matches a message when its var pattern matches the key and its app
//!   pattern the message's source; it sends the key with its prefix (or, for `^`, the part the
//!   single `*` matched). Each (wildcard route, key) pair becomes a route of its own, listed in
//!   the output summary under the key, with its own rate limit;
//! - a route with frequency F > 0 sends when at least 1/F s passed since its last send (its
//!   first message always goes); frequency 0 sends every message;
//! - adding a route equal to one already there (same key or patterns, name and address) does
//!   nothing.
//!
//! Unlike the reference, a wildcard route keeps its frequency, a learned route still checks
//! the message's source against its app pattern, and two wildcard routes matching one key
//! send it once each.

use std::collections::{BTreeMap, BTreeSet};

use moos_lite::db::filter::wild_cmp;

use crate::route::{Endpoint, InputSpec, Multicast, OutputSpec, RouteError, Source};

/// A route's index in the table, stable for the router's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RouteId(pub usize);

/// One send to do now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Delivery {
    pub route: RouteId,
    /// The name the message is sent under.
    pub dest_name: String,
    pub endpoint: Endpoint,
}

/// A subscription the share app needs in its DB.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Registration {
    Exact(String),
    Wildcard {
        var_pattern: String,
        app_pattern: String,
    },
}

/// One concrete route: a key sent as `dest_name` to `endpoint`.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteInfo {
    /// The key it shares.
    pub key: String,
    pub dest_name: String,
    pub endpoint: Endpoint,
    pub frequency: f64,
    /// `var_pattern:app_pattern` of the wildcard route it was made from.
    pub wildcard: Option<String>,
    /// MOOS time of its last send.
    pub last_sent: Option<f64>,
}

impl RouteInfo {
    fn due(&self, now: f64) -> bool {
        match self.last_sent {
            Some(last) if self.frequency > 0.0 => now - last >= 1.0 / self.frequency,
            _ => true,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
struct WildRoute {
    dest_name: String,
    endpoint: Endpoint,
    frequency: f64,
}

type Patterns = (String, String);
/// A wildcard route: its patterns and its index in their list.
type WildRef = (Patterns, usize);

/// The routing table of one share app.
#[derive(Debug, Clone, Default)]
pub struct Router {
    multicast: Multicast,
    routes: Vec<RouteInfo>,
    exact: BTreeMap<String, Vec<RouteId>>,
    wildcard: BTreeMap<Patterns, Vec<WildRoute>>,
    /// Routes made from wildcard routes: key -> ((patterns, index in their list), route).
    learned: BTreeMap<String, Vec<(WildRef, RouteId)>>,
    inputs: BTreeSet<Endpoint>,
}

impl Router {
    pub fn new(multicast: Multicast) -> Router {
        Router {
            multicast,
            ..Default::default()
        }
    }

    pub fn multicast(&self) -> &Multicast {
        &self.multicast
    }

    /// Adds an output's routes (all or none: every target is checked first). Returns whether
    /// the table changed.
    pub fn add_output(&mut self, spec: &OutputSpec) -> Result<bool, RouteError> {
        let endpoints = spec
            .targets
            .iter()
            .map(|t| self.multicast.endpoint(t))
            .collect::<Result<Vec<_>, _>>()?;
        let mut changed = false;
        for endpoint in endpoints {
            match &spec.source {
                Source::Exact(key) => {
                    let ids = self.exact.entry(key.clone()).or_default();
                    let dup = ids.iter().any(|id| {
                        let r = &self.routes[id.0];
                        r.dest_name == spec.dest_name && r.endpoint == endpoint
                    });
                    if !dup {
                        ids.push(RouteId(self.routes.len()));
                        self.routes.push(RouteInfo {
                            key: key.clone(),
                            dest_name: spec.dest_name.clone(),
                            endpoint,
                            frequency: spec.frequency,
                            wildcard: None,
                            last_sent: None,
                        });
                        changed = true;
                    }
                }
                Source::Wildcard {
                    var_pattern,
                    app_pattern,
                } => {
                    let list = self
                        .wildcard
                        .entry((var_pattern.clone(), app_pattern.clone()))
                        .or_default();
                    if !list
                        .iter()
                        .any(|w| w.dest_name == spec.dest_name && w.endpoint == endpoint)
                    {
                        list.push(WildRoute {
                            dest_name: spec.dest_name.clone(),
                            endpoint,
                            frequency: spec.frequency,
                        });
                        changed = true;
                    }
                }
            }
        }
        Ok(changed)
    }

    /// Adds an input's addresses (all or none). Listening twice on one address is an error, as
    /// in the reference. Returns the new addresses.
    pub fn add_input(&mut self, spec: &InputSpec) -> Result<Vec<Endpoint>, RouteError> {
        let mut new = Vec::new();
        for t in &spec.targets {
            let e = self.multicast.endpoint(t)?;
            if self.inputs.contains(&e) || new.contains(&e) {
                return Err(RouteError::DuplicateInput(e.summary()));
            }
            new.push(e);
        }
        self.inputs.extend(new.iter().cloned());
        Ok(new)
    }

    /// Where to send a message of `key` written by `src`, now (MOOS time `now`); marks each
    /// returned route as sent at `now`.
    pub fn route(&mut self, key: &str, src: &str, now: f64) -> Vec<Delivery> {
        let mut out = Vec::new();
        if let Some(ids) = self.exact.get(key) {
            for &id in ids {
                let r = &mut self.routes[id.0];
                if r.due(now) {
                    r.last_sent = Some(now);
                    out.push(Delivery {
                        route: id,
                        dest_name: r.dest_name.clone(),
                        endpoint: r.endpoint.clone(),
                    });
                }
            }
            return out;
        }
        let Router {
            wildcard,
            learned,
            routes,
            ..
        } = self;
        for ((var, app), list) in wildcard.iter() {
            if !(wild_cmp(var.as_bytes(), key.as_bytes())
                && wild_cmp(app.as_bytes(), src.as_bytes()))
            {
                continue;
            }
            for (i, w) in list.iter().enumerate() {
                let made = learned.entry(key.to_string()).or_default();
                let id = match made
                    .iter()
                    .find(|((p, j), _)| p.0 == *var && p.1 == *app && *j == i)
                {
                    Some((_, id)) => *id,
                    None => {
                        let id = RouteId(routes.len());
                        routes.push(RouteInfo {
                            key: key.to_string(),
                            dest_name: wildcard_name(var, &w.dest_name, key),
                            endpoint: w.endpoint.clone(),
                            frequency: w.frequency,
                            wildcard: Some(format!("{var}:{app}")),
                            last_sent: None,
                        });
                        made.push((((var.clone(), app.clone()), i), id));
                        id
                    }
                };
                let r = &mut routes[id.0];
                if r.due(now) {
                    r.last_sent = Some(now);
                    out.push(Delivery {
                        route: id,
                        dest_name: r.dest_name.clone(),
                        endpoint: r.endpoint.clone(),
                    });
                }
            }
        }
        out
    }

    /// Whether a received message of `key` from `src` is one this app subscribes to (and so
    /// must not be posted, or it would go straight back out): a key with exact routes, or one
    /// a wildcard route would take from that source.
    pub fn is_subscribed(&self, key: &str, src: &str) -> bool {
        self.exact.contains_key(key)
            || self.wildcard.keys().any(|(var, app)| {
                wild_cmp(var.as_bytes(), key.as_bytes()) && wild_cmp(app.as_bytes(), src.as_bytes())
            })
    }

    /// The subscriptions the routes need, exact names first.
    pub fn registrations(&self) -> Vec<Registration> {
        let exact = self.exact.keys().map(|k| Registration::Exact(k.clone()));
        let wild = self.wildcard.keys().map(|(v, a)| Registration::Wildcard {
            var_pattern: v.clone(),
            app_pattern: a.clone(),
        });
        exact.chain(wild).collect()
    }

    /// Every address an output may send to (exact and wildcard routes), sorted.
    pub fn output_endpoints(&self) -> BTreeSet<Endpoint> {
        let exact = self
            .exact
            .values()
            .flatten()
            .map(|id| &self.routes[id.0].endpoint);
        let wild = self.wildcard.values().flatten().map(|w| &w.endpoint);
        exact.chain(wild).cloned().collect()
    }

    /// The addresses listened on, in the reference's order (host text, then port).
    pub fn inputs(&self) -> impl Iterator<Item = &Endpoint> {
        self.inputs.iter()
    }

    /// Every concrete route (exact and learned), by id.
    pub fn routes(&self) -> impl Iterator<Item = (RouteId, &RouteInfo)> {
        self.routes.iter().enumerate().map(|(i, r)| (RouteId(i), r))
    }

    pub fn route_info(&self, id: RouteId) -> Option<&RouteInfo> {
        self.routes.get(id.0)
    }

    /// Wildcard routes as `var:app->dest_name<key>:address`, for the AppCast.
    pub fn wildcard_routes(&self) -> Vec<(String, String, &Endpoint, f64)> {
        self.wildcard
            .iter()
            .flat_map(|((v, a), list)| {
                list.iter().map(move |w| {
                    (
                        format!("{v}:{a}"),
                        w.dest_name.clone(),
                        &w.endpoint,
                        w.frequency,
                    )
                })
            })
            .collect()
    }

    /// The routes each key goes out on now: exact routes, else the learned ones.
    fn routes_in_effect(&self) -> BTreeMap<&str, Vec<RouteId>> {
        let mut m: BTreeMap<&str, Vec<RouteId>> = BTreeMap::new();
        for (k, ids) in &self.learned {
            m.insert(k, ids.iter().map(|(_, id)| *id).collect());
        }
        for (k, ids) in &self.exact {
            m.insert(k, ids.clone());
        }
        m
    }

    /// `PSHARE_OUTPUT_SUMMARY`: `key->dest:host:port[:multicast_N] & dest2:..., key2->...`,
    /// keys in byte order, each key's routes in the order they were added (the reference's).
    pub fn output_summary(&self) -> String {
        self.routes_in_effect()
            .into_iter()
            .map(|(key, ids)| {
                let routes: Vec<String> = ids
                    .iter()
                    .map(|id| {
                        let r = &self.routes[id.0];
                        format!("{}:{}", r.dest_name, r.endpoint.summary())
                    })
                    .collect();
                format!("{key}->{}", routes.join(" & "))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// `PSHARE_INPUT_SUMMARY`: `host:port[:multicast_N],...` in address order.
    pub fn input_summary(&self) -> String {
        self.inputs
            .iter()
            .map(Endpoint::summary)
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// The name a wildcard route sends `key` under: `prefix + key`, or with `^` and a var pattern
/// of one `*`, the part of `key` the `*` matched.
fn wildcard_name(var_pattern: &str, dest: &str, key: &str) -> String {
    if dest == "^" && var_pattern.matches('*').count() == 1 {
        let star = var_pattern.find('*').expect("one star");
        let (before, after) = (star, var_pattern.len() - star - 1);
        let part = (key.len() >= before + after)
            .then(|| key.get(before..key.len() - after))
            .flatten();
        return part.unwrap_or(key).to_string();
    }
    format!("{dest}{key}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::{
        Command, parse_command, parse_input, parse_output, parse_shorthand_outputs,
    };

    fn router(outputs: &[&str]) -> Router {
        let mut r = Router::new(Multicast::default());
        for o in outputs {
            r.add_output(&parse_output(o).unwrap()).unwrap();
        }
        r
    }

    fn sends(r: &mut Router, key: &str, src: &str, now: f64) -> Vec<String> {
        r.route(key, src, now)
            .into_iter()
            .map(|d| format!("{}@{}", d.dest_name, d.endpoint))
            .collect()
    }

    #[test]
    fn exact_routes_rename_and_fan_out() {
        let mut r = router(&["src_name=X,dest_name=Y,route=localhost:9010&multicast_8"]);
        assert_eq!(
            sends(&mut r, "X", "app", 0.0),
            ["Y@localhost:9010", "Y@224.1.1.11:24468"]
        );
        assert!(sends(&mut r, "Z", "app", 0.0).is_empty());
        assert_eq!(r.registrations(), [Registration::Exact("X".into())]);
    }

    #[test]
    fn exact_routes_win_over_wildcards() {
        let mut r = router(&[
            "src_name=SHARE_D,route=localhost:9931",
            "src_name=SHARE_*:*,dest_name=W_,route=localhost:9931",
        ]);
        assert_eq!(
            sends(&mut r, "SHARE_D", "uPokeDB", 0.0),
            ["SHARE_D@localhost:9931"]
        );
        assert_eq!(
            sends(&mut r, "SHARE_X", "uPokeDB", 0.0),
            ["W_SHARE_X@localhost:9931"]
        );
        assert!(sends(&mut r, "OTHER", "uPokeDB", 0.0).is_empty());
    }

    #[test]
    fn app_patterns_are_checked_on_every_message() {
        let mut r = router(&["src_name=*_WARNING:ST?,route=localhost:8009"]);
        assert_eq!(
            sends(&mut r, "A_WARNING", "STX", 0.0),
            ["A_WARNING@localhost:8009"]
        );
        assert!(sends(&mut r, "A_WARNING", "STXY", 0.0).is_empty());
        assert!(sends(&mut r, "A_WARNING", "pNav", 0.0).is_empty());
        assert_eq!(
            r.registrations(),
            [Registration::Wildcard {
                var_pattern: "*_WARNING".into(),
                app_pattern: "ST?".into()
            }]
        );
    }

    #[test]
    fn the_caret_names_by_what_the_star_matched() {
        let mut r = router(&[
            "src_name=*_X,dest_name=^,route=h:1",
            "src_name=NAV_*,dest_name=^,route=h:2",
        ]);
        assert_eq!(sends(&mut r, "A_X", "p", 0.0), ["A@h:1"]);
        assert_eq!(sends(&mut r, "NAV_SPEED", "p", 0.0), ["SPEED@h:2"]);
        assert_eq!(wildcard_name("A*B", "^", "AxyzB"), "xyz");
        assert_eq!(wildcard_name("*", "^", "ANY"), "ANY");
        assert_eq!(wildcard_name("A*B*", "^", "AxB"), "^AxB");
    }

    #[test]
    fn two_wildcards_send_once_each() {
        let mut r = router(&[
            "src_name=S*,dest_name=A_,route=h:1",
            "src_name=*T,dest_name=B_,route=h:2",
        ]);
        assert_eq!(sends(&mut r, "ST", "p", 0.0), ["B_ST@h:2", "A_ST@h:1"]);
        assert_eq!(sends(&mut r, "ST", "p", 1.0), ["B_ST@h:2", "A_ST@h:1"]);
    }

    #[test]
    fn frequency_limits_each_route() {
        let mut r = router(&[
            "src_name=X,route=h:1,frequency=2",
            "src_name=X,dest_name=X2,route=h:2",
            "src_name=W*,route=h:3,frequency=1",
        ]);
        let times = [0.0, 0.2, 0.49, 0.5, 0.7, 1.0, 1.01];
        let by_route: Vec<Vec<String>> =
            times.iter().map(|&t| sends(&mut r, "X", "p", t)).collect();
        assert_eq!(
            by_route,
            [
                vec!["X@h:1", "X2@h:2"],
                vec!["X2@h:2"],
                vec!["X2@h:2"],
                vec!["X@h:1", "X2@h:2"],
                vec!["X2@h:2"],
                vec!["X@h:1", "X2@h:2"],
                vec!["X2@h:2"],
            ]
        );
        // learned routes keep their wildcard's rate, per key
        assert_eq!(sends(&mut r, "W1", "p", 0.0).len(), 1);
        assert_eq!(sends(&mut r, "W2", "p", 0.5).len(), 1);
        assert_eq!(sends(&mut r, "W1", "p", 0.5).len(), 0);
        assert_eq!(sends(&mut r, "W1", "p", 1.0).len(), 1);
    }

    #[test]
    fn equal_routes_are_added_once() {
        let mut r = Router::new(Multicast::default());
        let o = parse_output("src_name=X,route=h:1&multicast_2").unwrap();
        assert!(r.add_output(&o).unwrap());
        assert!(!r.add_output(&o).unwrap());
        let w = parse_output("src_name=X*,route=h:1").unwrap();
        assert!(r.add_output(&w).unwrap());
        assert!(!r.add_output(&w).unwrap());
        assert_eq!(sends(&mut r, "X", "p", 0.0).len(), 2);
        let mut ends: Vec<String> = r.output_endpoints().iter().map(|e| e.to_string()).collect();
        ends.sort();
        assert_eq!(ends, ["224.1.1.11:24462", "h:1"]);
    }

    #[test]
    fn a_bad_target_adds_nothing() {
        let mut r = Router::new(Multicast {
            address: "224.1.1.11".into(),
            base_port: 65500,
        });
        let o = parse_output("src_name=X,route=h:1&multicast_100").unwrap();
        assert!(matches!(
            r.add_output(&o),
            Err(RouteError::ChannelPort { .. })
        ));
        assert!(r.route("X", "p", 0.0).is_empty());
        assert!(r.registrations().is_empty());
    }

    #[test]
    fn inputs_once_each() {
        let mut r = Router::new(Multicast::default());
        let new = r
            .add_input(&parse_input("route=localhost:9067&multicast_9").unwrap())
            .unwrap();
        assert_eq!(new.len(), 2);
        assert_eq!(
            r.add_input(&parse_input("route=multicast_3&multicast_9").unwrap()),
            Err(RouteError::DuplicateInput(
                "224.1.1.11:24469:multicast_9".into()
            ))
        );
        assert_eq!(r.inputs().count(), 2, "all or none");
        assert!(r.add_input(&parse_input("route=h:1&h:1").unwrap()).is_err());
    }

    #[test]
    fn subscribed_keys_are_not_reposted() {
        let r = router(&["src_name=X,route=h:1", "src_name=NAV_*:uSim*,route=h:1"]);
        assert!(r.is_subscribed("X", "anyone"));
        assert!(r.is_subscribed("NAV_X", "uSimAUV"));
        assert!(!r.is_subscribed("NAV_X", "pShare"));
        assert!(!r.is_subscribed("Y", "anyone"));
    }

    #[test]
    fn summaries_in_the_reference_format() {
        let mut r = Router::new(Multicast::default());
        for o in
            parse_shorthand_outputs("X->Y:165.45.3.61:9000 & Z:multicast_8,K->K:192.168.66.12:3000")
                .unwrap()
        {
            r.add_output(&o).unwrap();
        }
        r.add_output(
            &parse_output("src_name=SHARE_*:*,dest_name=W_,route=localhost:9931").unwrap(),
        )
        .unwrap();
        assert_eq!(
            r.output_summary(),
            "K->K:192.168.66.12:3000, X->Y:165.45.3.61:9000 & Z:224.1.1.11:24468:multicast_8"
        );
        // a wildcard route shows under each key it has sent
        r.route("SHARE_X", "uPokeDB", 0.0);
        assert_eq!(
            r.output_summary(),
            "K->K:192.168.66.12:3000, SHARE_X->W_SHARE_X:localhost:9931, \
             X->Y:165.45.3.61:9000 & Z:224.1.1.11:24468:multicast_8"
        );
        assert_eq!(r.input_summary(), "");
        r.add_input(&parse_input("route=localhost:9001&multicast_18&multicast_2").unwrap())
            .unwrap();
        r.add_input(&parse_input("route=127.0.0.1:9200").unwrap())
            .unwrap();
        // host text, then port: "127..." < "224..." < "localhost"
        assert_eq!(
            r.input_summary(),
            "127.0.0.1:9200,224.1.1.11:24462:multicast_2,224.1.1.11:24478:multicast_18,localhost:9001"
        );
    }

    #[test]
    fn run_time_commands_add_routes() {
        let mut r = Router::new(Multicast::default());
        match parse_command("cmd=output,src_name=P,dest_name=H,route=multicast_9,frequency=10.0")
            .unwrap()
        {
            Command::Output(o) => assert!(r.add_output(&o).unwrap()),
            other => panic!("{other:?}"),
        }
        assert_eq!(r.output_summary(), "P->H:224.1.1.11:24469:multicast_9");
        assert_eq!(sends(&mut r, "P", "x", 0.0).len(), 1);
        assert_eq!(sends(&mut r, "P", "x", 0.05).len(), 0);
        assert_eq!(sends(&mut r, "P", "x", 0.1).len(), 1);
    }
}
