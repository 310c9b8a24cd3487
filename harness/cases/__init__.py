"""Test cases: loading and validating the YAML scenario files, and the published JSON Schema."""

from harness.cases.loader import SHIPPED_CASES, Case, Expectation, case_files, load_case, load_schema, parse_case

__all__ = ["SHIPPED_CASES", "Case", "Expectation", "case_files", "load_case", "load_schema", "parse_case"]
