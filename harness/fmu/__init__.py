"""The FMUs: their variable table, build, back-to-back check, SSP and Cross-Check export."""
