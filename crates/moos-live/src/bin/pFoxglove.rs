fn main() -> std::process::ExitCode {
    moos_lite::app::run::<moos_live::Foxglove>()
}
