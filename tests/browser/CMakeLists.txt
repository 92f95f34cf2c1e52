# Browser tests of hair-server's web console (label `browser`): node runs console_test.mjs, whose
# playwright-core (tests/browser/node_modules from the committed package-lock.json; `npm ci` in
# deploy/install-deps.sh) drives Debian's chromium headless against a real hair-server with four
# simulated hair-node stations. Screenshots and the processes' logs go to artifacts/ here.
find_program(HAIR_NODEJS node)
find_program(HAIR_CHROMIUM chromium PATHS /usr/bin)
if(HAIR_NODEJS AND HAIR_CHROMIUM)
  add_test(NAME browser_console
    COMMAND ${HAIR_NODEJS} ${CMAKE_CURRENT_SOURCE_DIR}/console_test.mjs --build ${PROJECT_BINARY_DIR}
      --artifacts ${CMAKE_CURRENT_BINARY_DIR}/artifacts --chromium ${HAIR_CHROMIUM})
  # Under a sanitizer every program runs several times slower (HAIR_TEST_TIME_SCALE stretches the
  # test's own waits).
  if(HAIR_SANITIZE)
    set(browser_timeout 1800)
  else()
    set(browser_timeout 300)
  endif()
  set_tests_properties(browser_console PROPERTIES LABELS browser RUN_SERIAL TRUE TIMEOUT ${browser_timeout})
else()
  message(WARNING "node or chromium not found: the browser tests are not registered (deploy/install-deps.sh installs both)")
endif()
