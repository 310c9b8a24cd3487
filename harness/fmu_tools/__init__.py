"""Tools that use the FMUs: the back-to-back check and its benchmark (`check`), the fuzzer
(`fuzz`), SSP and FMI Cross-Check export (`ssp`). Above the back-ends; `harness.fmu` (the
FMUs' table and build) sits below them."""
