fn main() {
    // Grammars live beside the Rust code (src/**/*.lalrpop) and are generated into OUT_DIR.
    lalrpop::Configuration::new()
        .use_cargo_dir_conventions()
        .emit_rerun_directives(true)
        .process()
        .expect("lalrpop failed to process the grammar");
}
