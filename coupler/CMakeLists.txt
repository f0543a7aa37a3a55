# coupler/: one folder per role (README.md).
#   protocol/   SCP/1's messages, codec and the coupling mesh: plain types without ZeroMQ,
#               which is all the solver cores depend on
#   case/       the case-file reader and every component's schema
#   transport/  the ZeroMQ transport, CURVE keys and the participant API: what a participant
#               program links
#   cosim/      the cosim program, which starts, schedules and checks the participants
add_subdirectory(protocol)
add_subdirectory(case)
add_subdirectory(transport)
add_subdirectory(cosim)
