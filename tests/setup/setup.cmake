# The build set-up itself: configuring twice changes nothing (so nothing rebuilds).
add_test(NAME setup.configure_twice
         COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/configure_twice.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(setup.configure_twice PROPERTIES LABELS setup TIMEOUT 120)
