# Test-only packages (host_tools/setup/packages-test.txt). A tree configured without one still
# configures: what needs it is left out, with one line that names the Debian package and the command that
# installs it. The README's test command configures with RETRO_REQUIRE_TEST_PACKAGES=ON, so there a
# missing package fails the configure instead of silently shrinking the suite; every missing package is
# listed before the configure stops (SEND_ERROR, not FATAL_ERROR).
option(RETRO_REQUIRE_TEST_PACKAGES
       "Fail the configure when a test-only package is missing (the README's test command sets it)" OFF)

# retro_missing_test_package(<debian packages> <what is left out>)
function(retro_missing_test_package packages what)
  set(line "retro: ${what} left out: needs the Debian package(s) ${packages}; install with `sudo apt-get install ${packages}` or `bash host_tools/bootstrap.sh test`")
  if(RETRO_REQUIRE_TEST_PACKAGES)
    message(SEND_ERROR "${line}")
  else()
    message(NOTICE "${line}")
  endif()
endfunction()
