# cmake -DFILE=<generated .cxx> -P StripTypeRegistration.cmake
# fastddsgen 2.3 with -typeobject makes every constructor of every IDL struct call
# register<file>Types(): dozens of TypeObjectFactory::add_type_object calls under Fast DDS's
# global factory mutex, for each message constructed or copied (7 ms per feature batch, seconds
# per classifier cycle, and contention that delayed discovery). terrain::transport::Participant
# registers every TypeObject once before it creates any entity (RegisterAllTypeObjects), so
# the per-constructor calls are removed from the generated code.
file(READ "${FILE}" content)
string(REGEX REPLACE "// Just to register all known types\n[ \t]*register[A-Za-z0-9_]*Types\\(\\);"
       "// Type objects: registered once per process by terrain::transport::Participant." content "${content}")
file(WRITE "${FILE}" "${content}")
