# `undergrowth bench --quick` end to end (owner: sampler): every section is printed and every map
# is bit-identical for 1 and 2 threads (the command fails otherwise). Timings are not checked.
# Labelled slow: about half a minute in Release, far longer under the sanitizers.
undergrowth_cli_test(bench_quick_prints_every_section 0
  ARGS bench --quick
  STDOUT "Table 2 analogue.*model construction.*Per-sweep time.*Scaling with cells.*1000\\^2.*Large map.*ns/pt.*Scaling with points.*Anytime mode.*Memory.*maps bit-identical for 1 and 2 threads")
set_tests_properties(cli.bench_quick_prints_every_section PROPERTIES LABELS slow)
