fn main() {
    std::process::exit(flightbench_cli());
}

fn flightbench_cli() -> i32 {
    0
}
