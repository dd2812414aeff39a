/* A stand-in for Windows' bcryptprimitives.dll, for running our Windows builds under
 * Wine 8.0 only. Rust's standard library (1.78 and later) imports ProcessPrng from
 * bcryptprimitives.dll, which every Windows 10 and 11 ships; Wine 8.0 does not have the
 * DLL, so without it neither fes-ilc.exe nor our FMU DLLs load under Wine. ProcessPrng
 * fills the buffer from the system's random number generator; here from Wine's
 * BCryptGenRandom. Nothing of this is shipped: real Windows uses its own DLL. */
#include <windows.h>
#include <bcrypt.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length)
{
    while (length > 0) {
        ULONG chunk = length > 0x40000000 ? 0x40000000 : (ULONG)length;
        if (BCryptGenRandom(NULL, data, chunk, BCRYPT_USE_SYSTEM_PREFERRED_RNG) != 0)
            return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
