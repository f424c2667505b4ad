//! Compiles `c/control_loop.c` (C99) and `c/header_check.cpp` (C++17) against `../bumper-ffi/include/bumper.h` (with the warnings of a
//! careful project turned into errors) into static libraries linked into this crate.

fn main() {
    println!("cargo:rerun-if-changed=c/control_loop.c");
    println!("cargo:rerun-if-changed=../bumper-ffi/include/bumper.h");
    cc::Build::new()
        .file("c/control_loop.c")
        .include("../bumper-ffi/include")
        .flag_if_supported("-std=c99")
        .flag_if_supported("-Wall")
        .flag_if_supported("-Wextra")
        .flag_if_supported("-Wpedantic")
        .flag_if_supported("-Werror")
        .compile("bumper_c_control_loop");
    println!("cargo:rerun-if-changed=c/header_check.cpp");
    cc::Build::new()
        .cpp(true)
        .file("c/header_check.cpp")
        .include("../bumper-ffi/include")
        .flag_if_supported("-std=c++17")
        .flag_if_supported("-Wall")
        .flag_if_supported("-Wextra")
        .flag_if_supported("-Werror")
        .compile("bumper_cpp_header_check");
}
