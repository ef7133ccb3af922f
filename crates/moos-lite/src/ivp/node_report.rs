//! `NODE_REPORT` / `NODE_REPORT_LOCAL`, in pNodeReporter's field order:
//! `NAME=,X=,Y=,SPD=,HDG=,DEP=,LAT=,LON=,TYPE=,MODE=,ALLSTOP=,ALTITUDE=,INDEX=,YAW=,TIME=,LENGTH=`
//! (each of MODE to YAW, and LENGTH, only when known; INDEX, as pNodeReporter has it, not on
//! the first report). pMarineViewer draws a report of LENGTH metres at its depth; an
//! underwater type without DEP it refuses.

use super::kv::{KvError, format_num, num, parse_kv};

/// One vehicle's report. Positions in local metres (x east, y north), heading in compass
/// degrees, speed in m/s, depth in m.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeReport {
    pub name: String,
    pub x: f64,
    pub y: f64,
    pub spd: f64,
    pub hdg: f64,
    pub dep: f64,
    pub lat: Option<f64>,
    pub lon: Option<f64>,
    pub vtype: String,
    /// The helm's mode (pHelmIvP's `DRIVE`, `PARK` or its modes, `MODE@ACTIVE:SURVEYING`).
    pub mode: Option<String>,
    /// Why the helm stopped everything, or `clear`.
    pub allstop: Option<String>,
    /// \[m\] above the seabed.
    pub altitude: Option<f64>,
    /// The count of reports posted before this one (not written when 0).
    pub index: u64,
    /// \[rad\], counter-clockwise from east (pNodeReporter's, from the heading).
    pub yaw: Option<f64>,
    pub time: f64,
    /// \[m\].
    pub length: Option<f64>,
}

impl NodeReport {
    /// Reads a report; keys in any case. NAME, X and Y are required.
    pub fn parse(s: &str) -> Result<Self, KvError> {
        let mut r = NodeReport {
            x: f64::NAN,
            y: f64::NAN,
            ..Default::default()
        };
        for (k, v) in parse_kv(s)? {
            match k.to_ascii_uppercase().as_str() {
                "NAME" => r.name = v,
                "X" => r.x = num("X", &v)?,
                "Y" => r.y = num("Y", &v)?,
                "SPD" => r.spd = num("SPD", &v)?,
                "HDG" => r.hdg = num("HDG", &v)?,
                "DEP" => r.dep = num("DEP", &v)?,
                "LAT" => r.lat = Some(num("LAT", &v)?),
                "LON" => r.lon = Some(num("LON", &v)?),
                "TYPE" => r.vtype = v,
                "TIME" => r.time = num("TIME", &v)?,
                "MODE" => r.mode = Some(v),
                "ALLSTOP" => r.allstop = Some(v),
                "ALTITUDE" => r.altitude = Some(num("ALTITUDE", &v)?),
                "INDEX" => {
                    r.index = v.parse().map_err(|_| KvError::BadNumber {
                        key: "INDEX".into(),
                        value: v.clone(),
                    })?
                }
                "YAW" => r.yaw = Some(num("YAW", &v)?),
                "LENGTH" | "LEN" => r.length = Some(num("LENGTH", &v)?),
                _ => {}
            }
        }
        if r.name.is_empty() {
            return Err(KvError::Missing("NAME"));
        }
        if r.x.is_nan() {
            return Err(KvError::Missing("X"));
        }
        if r.y.is_nan() {
            return Err(KvError::Missing("Y"));
        }
        Ok(r)
    }

    /// The report in MOOS-IvP's field order.
    pub fn spec(&self) -> String {
        let mut s = format!(
            "NAME={},X={},Y={},SPD={},HDG={},DEP={}",
            self.name,
            format_num(self.x, 2),
            format_num(self.y, 2),
            format_num(self.spd, 2),
            format_num(self.hdg, 2),
            format_num(self.dep, 2)
        );
        if let (Some(lat), Some(lon)) = (self.lat, self.lon) {
            s.push_str(&format!(
                ",LAT={},LON={}",
                format_num(lat, 8),
                format_num(lon, 8)
            ));
        }
        s.push_str(&format!(",TYPE={}", self.vtype));
        if let Some(m) = &self.mode {
            s.push_str(&format!(",MODE={m}"));
        }
        if let Some(a) = &self.allstop {
            s.push_str(&format!(",ALLSTOP={a}"));
        }
        if let Some(a) = self.altitude {
            s.push_str(&format!(",ALTITUDE={}", format_num(a, 2)));
        }
        if self.index > 0 {
            s.push_str(&format!(",INDEX={}", self.index));
        }
        if let Some(y) = self.yaw {
            s.push_str(&format!(",YAW={}", format_num(y, 7)));
        }
        s.push_str(&format!(",TIME={}", format_num(self.time, 2)));
        if let Some(l) = self.length {
            s.push_str(&format!(",LENGTH={}", format_num(l, 2)));
        }
        s
    }

    /// pNodeReporter's YAW for a compass heading \[deg\]: `(90 − HDG)` in radians, wrapped to
    /// `[−π, π)`.
    pub fn yaw_of_heading(hdg: f64) -> f64 {
        let a = (90.0 - hdg).to_radians();
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let r = NodeReport::parse(
            "NAME=alpha,X=10.5,Y=-4,SPD=1.2,HDG=90,DEP=0,LAT=43.8,LON=-70.3,TYPE=UUV,TIME=1000.25",
        )
        .unwrap();
        assert_eq!(r.name, "alpha");
        assert_eq!((r.x, r.y, r.hdg), (10.5, -4.0, 90.0));
        assert_eq!(NodeReport::parse(&r.spec()).unwrap(), r);
    }

    #[test]
    fn the_fields_pnodereporter_writes_in_its_order() {
        let r = NodeReport {
            name: "auv1".into(),
            x: 12.3,
            y: -40.1,
            spd: 1.5,
            hdg: 181.5,
            dep: 7.0,
            vtype: "UUV".into(),
            mode: Some("DRIVE".into()),
            allstop: Some("clear".into()),
            altitude: Some(4.25),
            index: 57,
            yaw: Some(NodeReport::yaw_of_heading(181.5)),
            time: 1722950000.12,
            length: Some(1.6),
            ..Default::default()
        };
        assert_eq!(
            r.spec(),
            "NAME=auv1,X=12.3,Y=-40.1,SPD=1.5,HDG=181.5,DEP=7,TYPE=UUV,MODE=DRIVE,ALLSTOP=clear,ALTITUDE=4.25,INDEX=57,YAW=-1.5969763,TIME=1722950000.12,LENGTH=1.6"
        );
        assert_eq!(NodeReport::parse(&r.spec()).unwrap().spec(), r.spec());
        // the first report has no INDEX
        let first = NodeReport { index: 0, ..r };
        assert!(!first.spec().contains("INDEX"));
        assert!((NodeReport::yaw_of_heading(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((NodeReport::yaw_of_heading(90.0)).abs() < 1e-12);
    }

    #[test]
    fn required_fields() {
        assert!(NodeReport::parse("X=1,Y=2").is_err());
        assert!(NodeReport::parse("NAME=a,Y=2").is_err());
        assert!(NodeReport::parse("NAME=a,X=1,Y=nan").is_err());
        let r = NodeReport::parse("name=b,x=1,y=2").unwrap();
        assert_eq!(r.name, "b");
    }
}
