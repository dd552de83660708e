# Writes trial logs (data-schema/trial-log) while a trial runs.
eti_module(NAME recorder DEPS eti_trial eti_interaction eti_airway eti_sim eti_schema)
# Live input: OpenIGTLink client (Debian libopenigtlink-dev). Its headers are not warning-clean: include them as
# system headers.
find_package(OpenIGTLink REQUIRED PATHS /usr/lib/openigtlink)
target_include_directories(eti_recorder SYSTEM PRIVATE ${OpenIGTLink_INCLUDE_DIRS})
target_link_directories(eti_recorder PUBLIC ${OpenIGTLink_LIBRARY_DIRS})
find_package(Threads REQUIRED)
target_link_libraries(eti_recorder PRIVATE ${OpenIGTLink_LIBRARIES} Threads::Threads)
