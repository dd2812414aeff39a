fn main() {
    if std::env::var_os("CARGO_FEATURE_IMPORT").is_some() {
        cc::Build::new()
            .file("c/logger.c")
            .compile("fmi_boundary_logger");
        println!("cargo:rerun-if-changed=c/logger.c");
    }
}
