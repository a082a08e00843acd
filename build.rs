//! Builds csrc/jpeg_rows.c (the cropped luma decode that stops after its last row) against
//! the libjpeg-turbo that turbojpeg-sys builds and links (its headers from
//! DEP_TURBOJPEG_INCLUDE).

fn main() {
    println!("cargo:rerun-if-changed=csrc/jpeg_rows.c");
    let include = std::env::var("DEP_TURBOJPEG_INCLUDE")
        .expect("turbojpeg-sys gives its include directory (DEP_TURBOJPEG_INCLUDE)");
    let mut build = cc::Build::new();
    for dir in include.split(',') {
        build.include(dir);
    }
    build
        .file("csrc/jpeg_rows.c")
        .opt_level(3)
        .warnings(true)
        .compile("omnitrack_jpeg_rows");
}
