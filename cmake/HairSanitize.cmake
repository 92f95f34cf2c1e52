# Sanitizer builds (deploy/run-tests.sh --sanitize): the whole tree, programs and tests, under
# AddressSanitizer with UndefinedBehaviorSanitizer ("address") or ThreadSanitizer ("thread"),
# each in a build folder of its own. A finding stops the program (no recovery), so a test that
# hits one fails.
set(HAIR_SANITIZE "" CACHE STRING "Build under sanitizers: address (ASan + UBSan), thread (TSan), or empty for none")
if(HAIR_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan (__SANITIZE_ADDRESS__) Eigen stops trusting malloc's 16-byte alignment and pads
  # its own blocks (handmade_aligned_malloc), while Debian's PCL, built without ASan, allocates
  # and frees the same Eigen types with plain malloc and free: a block made on one side and freed
  # on the other is an alloc-dealloc mismatch (GlobalRegistration, hair-fuse). ASan's malloc on
  # x86-64 aligns to 16 bytes like glibc's, so tell Eigen so and both sides agree again.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
elseif(HAIR_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT HAIR_SANITIZE STREQUAL "")
  message(FATAL_ERROR "HAIR_SANITIZE='${HAIR_SANITIZE}': expected address, thread or empty")
endif()
