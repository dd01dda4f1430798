#!/bin/sh
# KernelObjects.CallNoSharedFunction: the vectorized kernels (core/src/simd_*.cpp) are compiled
# with different instruction sets. A function with vague linkage (nm type W) that two of them
# emit is merged by the linker into one copy: a kernel calling it could run another
# instruction set's code (AVX-512 on an AVX2 machine). Each kernel's entry function is
# flattened; this checks that no code of the kernel calls such a function, other than its own
# instruction set's (the name mentions it). Arguments: the object files of spm_core (the others are ignored).
status=0
found=0
for obj in "$@"; do
  case "$obj" in
    *simd_sse2.cpp.o) isa=sse2 ;;
    *simd_avx2.cpp.o) isa=avx2 ;;
    *simd_avx512.cpp.o) isa=avx512 ;;
    *) continue ;;
  esac
  found=$((found + 1))
  # Calls (and jumps) from the kernel's own code, every function but the shared ones, to a
  # shared one: a weak function whose name does not mention this instruction set.
  bad=$(objdump -dr "$obj" | awk -v isa="$isa" -v weak="$(nm --defined-only "$obj" | awk '$2 == "W" { print $3 }' | tr '\n' ' ')" '
    BEGIN { n = split(weak, w, " "); for (i = 1; i <= n; ++i) is_weak[w[i]] = 1 }
    /^[0-9a-f]+ <.*>:$/ { fn = substr($2, 2, length($2) - 3); next }
    /R_X86_64_(PLT|PC)32/ {
      c = $3; sub(/[-+]0x[0-9a-f]+$/, "", c)
      # kernel code: not weak, or weak of this instruction set; a shared callee: weak, not
      if ((!(fn in is_weak) || index(fn, isa)) && (c in is_weak) && !index(c, isa)) print c
    }' | sort -u)
  for pair in $bad; do
    name=$(echo "$pair" | c++filt)
    case "$name" in
      *"$isa"*) ;;
      *)
        echo "$obj: the kernel calls $name, which another kernel file may also emit"
        status=1
        ;;
    esac
  done
done
if [ "$found" -ne 3 ]; then
  echo "expected the three kernel objects, found $found"
  exit 1
fi
exit $status
