fn main() -> std::process::ExitCode {
    moos_lite::app::run::<p_safety_envelope::SafetyEnvelope>()
}
