# Runs the command given with the private environment of tests/lib/isolate.sh (BUILD= says
# which build tree), for a program that is no shell script: `make bench` runs lavabench so.
. tests/lib/isolate.sh
"$@"
