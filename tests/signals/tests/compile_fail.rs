//! A signal-hungry sensor/controller only compiles with plants that provide the signal; the
//! error names the plant and the missing signal (`ui/*.stderr`).

#[test]
fn signal_needs_a_plant_that_provides_it() {
    let t = trybuild::TestCases::new();
    t.compile_fail("ui/*.rs");
}
