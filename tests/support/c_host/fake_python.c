/* A stand-in for python3X.dll (built as python340.dll) and python3.dll, for the misuse fuzzer under wine: preloaded by the host, it
 * makes the win64 loader take the Python of the process (Py_IsInitialized() is 1) and go on to load
 * pythonfmu's binary, which there is fake_pythonfmu.c. Nothing else of CPython is needed for that. */
__declspec(dllexport) int Py_IsInitialized(void)
{
    return 1;
}
