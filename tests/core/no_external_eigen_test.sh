#!/usr/bin/env bash
# Every Eigen template our code calls is instantiated in our own objects. A translation unit
# that uses a member declared in Eigen/Core but defined in another module header (cross()
# lives in Eigen/Geometry) without including that header still compiles and links: the call
# binds to whatever shared library exports that instantiation, as an out-of-line call
# through the PLT, compiled with that library's flags.
#   no_external_eigen_test.sh LIBRARY...
# Mangled names are matched (a demangled function template starts with its return type),
# and a library nm cannot read fails the test rather than passing it.
set -euo pipefail
status=0
for lib in "$@"; do
  symbols=$(nm --undefined-only "$lib")
  undefined=$(grep -E '^ +U _ZN[VKRO]*5Eigen' <<<"$symbols" | c++filt || true)
  if [[ -n "$undefined" ]]; then
    echo "$lib calls Eigen code it does not instantiate (include the Eigen module header that defines it):"
    echo "$undefined"
    status=1
  fi
done
[[ $status -eq 0 ]] && echo "no undefined Eigen symbols in $# libraries"
exit $status
