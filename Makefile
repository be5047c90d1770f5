# fiberflow: the two Quick-start targets (see README) and their pieces.
.PHONY: demo test test-rust bench

demo:
	cargo run --release -p fiberflow-core --example demo

test: test-rust

test-rust:
	cargo fmt --all --check
	cargo clippy --release --all-targets -- -D warnings
	cargo test --release

bench:
	cargo bench -p fiberflow-core --bench fluid
