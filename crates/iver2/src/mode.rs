//! The front seat's mode, `$OSI` field 2 (FRONTSEAT.md, "Modes").

/// The mode named by the first character of `$OSI` field 2 (FRONTSEAT.md, table "Modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// `N`: running a UVC mission.
    Normal,
    /// `S`: the front seat is idle.
    Stopped,
    /// `P`: the front seat is in control.
    Parking,
    /// `M`.
    ManualOverride,
    /// `m` (sent as `mP`).
    ManualParking,
    /// `A`.
    Servo,
    /// `W`.
    Mission,
    /// Any other first character, or `None` for an empty field: treat as idle, warn.
    Unknown(Option<char>),
}

/// Who has the helm, as the backseat sees it from the mode (FRONTSEAT.md, "Modes", last
/// column; the same three states as goby's front-seat interface).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrontSeatState {
    /// Stopped, or a mode this crate does not know: nothing to command.
    Idle,
    /// Parking: the front seat is in control and will not follow `$OMS`.
    InControl,
    /// The backseat may command with `$OMS`.
    AcceptingCommands,
}

impl Mode {
    /// The mode of a whole `$OSI` field 2 (its first character decides).
    pub fn from_field(field: &str) -> Mode {
        match field.chars().next() {
            Some(c) => Mode::from_char(c),
            None => Mode::Unknown(None),
        }
    }

    pub fn from_char(c: char) -> Mode {
        match c {
            'N' => Mode::Normal,
            'S' => Mode::Stopped,
            'P' => Mode::Parking,
            'M' => Mode::ManualOverride,
            'm' => Mode::ManualParking,
            'A' => Mode::Servo,
            'W' => Mode::Mission,
            other => Mode::Unknown(Some(other)),
        }
    }

    /// The first character of the field, as the table gives it (`None` for an empty field).
    pub fn letter(self) -> Option<char> {
        match self {
            Mode::Normal => Some('N'),
            Mode::Stopped => Some('S'),
            Mode::Parking => Some('P'),
            Mode::ManualOverride => Some('M'),
            Mode::ManualParking => Some('m'),
            Mode::Servo => Some('A'),
            Mode::Mission => Some('W'),
            Mode::Unknown(c) => c,
        }
    }

    /// The whole field a front seat sends for this mode: the letter, and `mP` for manual
    /// parking.
    pub fn field(self) -> String {
        match self {
            Mode::ManualParking => "mP".to_owned(),
            other => other.letter().map(String::from).unwrap_or_default(),
        }
    }

    /// The table's name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Normal => "normal",
            Mode::Stopped => "stopped",
            Mode::Parking => "parking",
            Mode::ManualOverride => "manual override",
            Mode::ManualParking => "manual parking",
            Mode::Servo => "servo",
            Mode::Mission => "mission",
            Mode::Unknown(_) => "unknown",
        }
    }

    pub fn front_seat_state(self) -> FrontSeatState {
        match self {
            Mode::Stopped | Mode::Unknown(_) => FrontSeatState::Idle,
            Mode::Parking => FrontSeatState::InControl,
            Mode::Normal
            | Mode::ManualOverride
            | Mode::ManualParking
            | Mode::Servo
            | Mode::Mission => FrontSeatState::AcceptingCommands,
        }
    }

    /// Does the vehicle follow the backseat's `$OMS` in this mode, by this stack's rule? Normal,
    /// servo and mission mode do. Manual override (`M`, `mP`) does not: a person has the
    /// vehicle, so iIver2 sends nothing and the simulated front seat drops the backseat's
    /// helm. goby counts those two as accepting ([`Mode::backseat_may_command`]); a backseat
    /// fighting the person at the controls is the failure this rule rules out.
    pub fn follows_remote_helm(self) -> bool {
        matches!(self, Mode::Normal | Mode::Servo | Mode::Mission)
    }

    /// May the backseat command the vehicle with `$OMS` in this mode (the table's last column;
    /// unknown modes are idle)?
    pub fn backseat_may_command(self) -> bool {
        self.front_seat_state() == FrontSeatState::AcceptingCommands
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_of_modes() {
        let table = [
            ("N", Mode::Normal, "normal", true),
            ("S", Mode::Stopped, "stopped", false),
            ("P", Mode::Parking, "parking", false),
            ("M", Mode::ManualOverride, "manual override", true),
            ("mP", Mode::ManualParking, "manual parking", true),
            ("A", Mode::Servo, "servo", true),
            ("W", Mode::Mission, "mission", true),
            ("X", Mode::Unknown(Some('X')), "unknown", false),
            ("", Mode::Unknown(None), "unknown", false),
        ];
        for (field, mode, name, may) in table {
            assert_eq!(Mode::from_field(field), mode, "{field}");
            assert_eq!(mode.name(), name);
            assert_eq!(mode.backseat_may_command(), may, "{field}");
            assert_eq!(mode.field(), field);
        }
        assert_eq!(Mode::from_field("m"), Mode::ManualParking);
        assert_eq!(Mode::from_field("NX"), Mode::Normal);
        assert_eq!(Mode::Parking.front_seat_state(), FrontSeatState::InControl);
        assert_eq!(Mode::Stopped.front_seat_state(), FrontSeatState::Idle);
    }
}
