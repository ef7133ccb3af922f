fn main() -> std::process::ExitCode {
    moos_lite::app::run::<i_iver2::IIver2>()
}
