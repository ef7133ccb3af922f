fn main() -> std::process::ExitCode {
    p_guide_dcf::main()
}
