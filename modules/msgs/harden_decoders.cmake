# cmake -DHEADERS="a.hpp;b.hpp" -P harden_decoders.cmake: run on lcm-gen's C++ headers after it
# writes them. lcm-gen 1.3.1's decoder checks a string's length field only against the bytes
# left: a length below 1 (a string's length counts its NUL) makes it compute `len - 1`, and for
# -2^31 that overflows into 2^31 - 1, so it copies 2 GB from past the end of the message (found
# by fuzzing: tests/fuzz/regressions/lcm). Every string decode here also refuses a length below
# 1, as a truncated message is refused (decode() returns -1). A header whose string fields and
# length checks do not pair up one to one (another lcm-gen) stops the build.
cmake_policy(SET CMP0007 NEW)
foreach(h IN LISTS HEADERS)
  if(h STREQUAL "")
    continue()
  endif()
  file(READ "${h}" text)
  string(REGEX MATCHALL "\n        std::string +[A-Za-z0-9_]+" fields "${text}")
  string(REGEX MATCHALL "if\\(__[A-Za-z0-9_]+_len__ > maxlen - pos\\)" checks "${text}")
  string(REGEX MATCHALL "if\\(__[A-Za-z0-9_]+_len__ < 1 \\|\\| " done "${text}")
  list(LENGTH done n_done)
  if(n_done GREATER 0 AND checks STREQUAL "")
    continue()  # lcm-gen left this header as it was (it skips inputs older than their output)
  endif()
  list(LENGTH fields n_fields)
  list(LENGTH checks n_checks)
  if(NOT n_fields EQUAL n_checks)
    message(FATAL_ERROR "${h}: ${n_fields} string fields but ${n_checks} length checks: lcm-gen's output is not the one harden_decoders.cmake knows")
  endif()
  string(REGEX REPLACE "if\\(__([A-Za-z0-9_]+)_len__ > maxlen - pos\\) return -1;"
         "if(__\\1_len__ < 1 || __\\1_len__ > maxlen - pos) return -1;  /* < 1: harden_decoders.cmake */" text "${text}")
  file(WRITE "${h}" "${text}")
endforeach()
