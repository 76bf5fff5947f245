# Makes the output folder of an earlier run (for cli.run_into_an_old_folder_removes_its_outputs):
#   cmake -DDIR=<folder> -P old_run_folder.cmake
# Its summary.json lists an output this version does not write; poses_vo.txt is a known name
# this run will not write; notes.txt is the user's and must survive.
file(REMOVE_RECURSE "${DIR}")
file(MAKE_DIRECTORY "${DIR}")
file(WRITE "${DIR}/summary.json" "{\n  \"outputs\": [{\n      \"file\": \"layer_of_a_newer_version.tif\"\n    }]\n}\n")
file(WRITE "${DIR}/layer_of_a_newer_version.tif" "old\n")
file(WRITE "${DIR}/poses_vo.txt" "# old\n")
file(WRITE "${DIR}/notes.txt" "the user's\n")
