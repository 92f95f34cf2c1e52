# Sanitizer builds (deploy/run-tests.sh --sanitize): the whole tree, programs and tests, under
# AddressSanitizer with UndefinedBehaviorSanitizer ("address") or ThreadSanitizer ("thread"),
# each in a build folder of its own. A finding stops the program (no recovery), so a test that
# hits one fails.
set(HAIR_SANITIZE "" CACHE STRING "Build under sanitizers: address (ASan + UBSan), thread (TSan), or empty for none")
if(HAIR_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(HAIR_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT HAIR_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HAIR_SANITIZE='${HAIR_SANITIZE}': expected address, thread or empty")
endif()
